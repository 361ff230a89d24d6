"""Tag (OMAR's ``simple_tag``): 3 predators chase a faster prey among 2 obstacles.

Entities: predators 0-2, prey 3 (radius 0.05), obstacles 4-5 (radius 0.2, colliding).
Observation of a predator (16): own velocity, own position, offsets to the 2 obstacles, offsets
to the other 2 predators and to the prey, the prey's velocity. The prey's (14): the same
without the prey velocity. Rewards: the chase rewards of :mod:`mcgd_envs.mpe.predator_prey`
with ``catch_reward = 10`` and ``bound_weight = 1``.
"""

from __future__ import annotations

from os import PathLike

from mcgd_envs.mpe.predator_prey import PredatorPreyScenario
from mcgd_envs.mpe.prey import PreyPolicy

PREY_SIZE = 0.05
NUM_OBSTACLES = 2
OBSTACLE_SIZE = 0.2
CATCH_REWARD = 10.0
BOUND_WEIGHT = 1.0
PREDATOR_COLOR = (0.85, 0.35, 0.35)
PREY_COLOR = (0.35, 0.85, 0.35)
OBSTACLE_COLOR = (0.25, 0.25, 0.25)


class TagScenario(PredatorPreyScenario):
    """OMAR's predator-prey task (see the module docstring).

    Args:
        prey_policy: ``None`` or ``"still"`` (the default still prey), ``"evader"`` (the
            scripted evader), a path to an OMAR checkpoint, or a callable
            (:mod:`mcgd_envs.mpe.prey`).
    """

    def __init__(self, prey_policy: PreyPolicy | str | PathLike | None = None) -> None:
        super().__init__(
            prey_size=PREY_SIZE,
            landmark_sizes=[OBSTACLE_SIZE] * NUM_OBSTACLES,
            landmark_colliding=[True] * NUM_OBSTACLES,
            landmark_colors=[OBSTACLE_COLOR] * NUM_OBSTACLES,
            agent_colors=(PREDATOR_COLOR, PREY_COLOR),
            catch_reward=CATCH_REWARD,
            bound_weight=BOUND_WEIGHT,
            prey_policy=prey_policy,
        )
