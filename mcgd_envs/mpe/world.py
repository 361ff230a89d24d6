"""World (OMAR's ``simple_world``): 3 predators hunt a prey that eats food and hides in forests.

Entities: predators 0-2, prey 3 (radius 0.045), then the landmarks in OMAR's order: obstacle 4
(radius 0.2, colliding), food 5-6 (radius 0.03), forests 7-8 (radius 0.3); food and forests do
not collide.

Observation of a predator (24): own velocity, own position, offsets to the 5 landmarks, offsets
to the other 2 predators and to the prey, the prey's velocity, then ``in_forest`` (2): +1 for
each forest the observer touches, else -1. The prey's (22): the same without the prey velocity.

Forests hide nobody by default. OMAR's ``simple_world`` carries the hiding rule of openai's
``simple_world_comm`` (an observer sees another agent only when both are in the same forest or
both are outside every forest) but marks every agent a "leader", and leaders see everyone; its
datasets were recorded that way. ``forest_hiding=True`` applies the rule to everyone: the
offset to a hidden agent, and the prey velocity when the prey is hidden, read zero.

Rewards: the chase rewards of :mod:`mcgd_envs.mpe.predator_prey` with ``catch_reward = 5`` and
``bound_weight = 2``; the prey also gets +2 per food it touches and ``+0.05 *`` its distance to
the nearest food (OMAR's and openai's sign; mpe2 subtracts it).
"""

from __future__ import annotations

from os import PathLike

import numpy as np

from mcgd_envs.mpe.physics import Offsets
from mcgd_envs.mpe.predator_prey import (
    NUM_PREDATORS,
    OWN_STATE_COLUMNS,
    PREY,
    PredatorPreyScenario,
)
from mcgd_envs.mpe.prey import PreyPolicy

PREY_SIZE = 0.045
OBSTACLE_SIZE, FOOD_SIZE, FOREST_SIZE = 0.2, 0.03, 0.3
NUM_FOOD, NUM_FORESTS = 2, 2
CATCH_REWARD = 5.0
BOUND_WEIGHT = 2.0
FOOD_REWARD = 2.0
FOOD_DISTANCE_WEIGHT = 0.05
PREDATOR_COLOR = (0.65, 0.15, 0.15)
PREY_COLOR = (0.15, 0.65, 0.15)
OBSTACLE_COLOR = (0.25, 0.25, 0.25)
FOOD_COLOR = (0.15, 0.15, 0.65)
FOREST_COLOR = (0.6, 0.9, 0.6)


class WorldScenario(PredatorPreyScenario):
    """OMAR's predator-prey task with food and forests (see the module docstring).

    Args:
        prey_policy: ``None`` or ``"still"`` (the default still prey), ``"evader"`` (the
            scripted evader), a path to an OMAR checkpoint, or a callable
            (:mod:`mcgd_envs.mpe.prey`).
        forest_hiding: hide agents in forests from observers outside them (not OMAR's rule).
    """

    def __init__(
        self,
        prey_policy: PreyPolicy | str | PathLike | None = None,
        forest_hiding: bool = False,
    ) -> None:
        super().__init__(
            prey_size=PREY_SIZE,
            landmark_sizes=[OBSTACLE_SIZE] + [FOOD_SIZE] * NUM_FOOD + [FOREST_SIZE] * NUM_FORESTS,
            landmark_colliding=[True] + [False] * (NUM_FOOD + NUM_FORESTS),
            landmark_colors=[OBSTACLE_COLOR]
            + [FOOD_COLOR] * NUM_FOOD
            + [FOREST_COLOR] * NUM_FORESTS,
            agent_colors=(PREDATOR_COLOR, PREY_COLOR),
            catch_reward=CATCH_REWARD,
            bound_weight=BOUND_WEIGHT,
            prey_policy=prey_policy,
            extra_obs=NUM_FORESTS,
        )
        self.forest_hiding = bool(forest_hiding)
        self.food = np.array(self.landmarks[1 : 1 + NUM_FOOD])
        forests = self.landmarks[1 + NUM_FOOD :]
        agents = np.arange(NUM_PREDATORS + 1)
        self._agent_forest = Offsets(
            np.repeat(agents, NUM_FORESTS).reshape(-1, NUM_FORESTS),
            np.tile(forests, len(agents)).reshape(-1, NUM_FORESTS),
        )
        self._forest_reach = (self.bodies.sizes[agents] + FOREST_SIZE)[:, None, None]
        self._prey_food = Offsets(np.full(NUM_FOOD, PREY), self.food)
        self._food_reach = PREY_SIZE + FOOD_SIZE
        # The other agents of every observer, in observation order, and where their offsets sit.
        self._others = np.array([[j for j in agents if j != i] for i in agents])
        self._others_start = OWN_STATE_COLUMNS + 2 * len(self.landmarks)
        self._prey_velocity_start = self._others_start + 2 * NUM_PREDATORS

    def observe(self, kinematics: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        predators, prey = super().observe(kinematics)
        inside = self._agent_forest.lengths(kinematics) < self._forest_reach
        if self.forest_hiding:
            self._hide(predators, prey, inside)
        in_forest = np.where(inside, 1.0, -1.0)
        return (
            np.concatenate([predators, in_forest[:NUM_PREDATORS]], axis=1),
            np.concatenate([prey, in_forest[PREY]], axis=0),
        )

    def _hide(self, predators: np.ndarray, prey: np.ndarray, inside: np.ndarray) -> None:
        """Zeroes, in place, what observers cannot see; ``inside`` is bool ``(4, forests, B)``."""
        same_forest = (inside[:, None] & inside[None, :]).any(axis=2)
        outside = ~inside.any(axis=1)
        visible = same_forest | (outside[:, None] & outside[None, :])
        sees = visible[np.arange(len(inside))[:, None], self._others]  # (observer, other, B)
        columns = slice(self._others_start, self._prey_velocity_start)
        predators[:, columns] *= sees[:NUM_PREDATORS].repeat(2, axis=1)
        prey_velocity = slice(self._prey_velocity_start, self._prey_velocity_start + 2)
        predators[:, prey_velocity] *= sees[:NUM_PREDATORS, -1:]
        prey[columns] *= sees[PREY].repeat(2, axis=0)

    def rewards(self, kinematics: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        predator, prey = super().rewards(kinematics)
        food = self._prey_food.lengths(kinematics)
        prey = prey + FOOD_REWARD * (food < self._food_reach).sum(axis=0)
        return predator, prey + FOOD_DISTANCE_WEIGHT * food.min(axis=0)
