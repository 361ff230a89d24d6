"""World (``mcgd/World-v0``): OMAR's ``simple_world``, predators hunt a prey among food and forests.

| | |
|---|---|
| Agents | ``predator_0``, ``predator_1``, ``predator_2`` |
| Action | ``Box(-1, 1, (2,), float32)``: force ``9 * speed * a``, max speed ``1.0 * speed`` |
| Observation | ``Box(-inf, inf, (24,), float32)`` |
| State | ``(72,)``: the three observations concatenated |
| Episode | 25 steps (``max_cycles``), truncation only |

Entities: predators (radius 0.075), the prey (radius 0.045, force ``16 * a``, max speed 1.3),
then 1 obstacle (radius 0.2, colliding), 2 food (0.03) and 2 forests (0.3), neither colliding.
Observation of a predator: own velocity, own position, offsets to the obstacle, the 2 food and
the 2 forests, offsets to the other 2 predators and to the prey, the prey's velocity, and
``in_forest`` (+1 / -1 for each forest the predator touches).

Reward (the same for every predator): ``-0.1 * sum_i |p_i - p_prey| + 5 * (predators touching
the prey)``. The prey's reward (``+0.1 * sum`` of distances, ``-5`` per touch, ``-2 *`` bound
penalty per axis, ``+2`` per food touched, ``+0.05 *`` distance to the nearest food) is reported
in ``infos[agent]["prey_reward"]``.

Forests: as in OMAR (whose agents all see everything), nobody is hidden; ``forest_hiding=True``
hides agents in a forest from observers outside it (openai's ``simple_world_comm`` rule for
non-leaders: the hidden offsets, and the prey velocity, read zero).

The prey acts on its 22-dim observation through ``prey_policy`` (:mod:`mcgd_envs.mpe.prey`;
default ``"still"``, the stand-in for OMAR's prey; ``"evader"``, the scripted evader; a path to
OMAR's ``pretrained_adv_model.pt``; or a callable ``(B, 22) -> (B, 2)``). Reset: agents
``U(-1, 1)``, landmarks ``U(-0.9, 0.9)``, then the predators' speed multipliers ``U(speed_range)``.

>>> from mcgd_envs.mpe import world_v0
>>> env = world_v0.parallel_env()
>>> observations, infos = env.reset(seed=0)

Arguments: ``max_cycles=25``, ``speed_range=(0.8, 1.0)``, ``prey_policy=None``,
``forest_hiding=False``, ``render_mode=None | "human" | "rgb_array"``.
"""

from __future__ import annotations

from os import PathLike
from typing import Any

from mcgd_envs.mpe.parallel import MPEParallelEnv, pettingzoo_constructors, task_metadata
from mcgd_envs.mpe.prey import PreyPolicy
from mcgd_envs.mpe.vector import MPEVectorEnv
from mcgd_envs.mpe.world import WorldScenario


class raw_env(MPEParallelEnv):  # noqa: N801  (PettingZoo's name for the base class)
    """World through PettingZoo's parallel API; ``options`` are :class:`MPEParallelEnv`'s
    (``max_cycles``, ``speed_range``, ``render_mode``)."""

    metadata = task_metadata("world_v0")

    def __init__(
        self,
        prey_policy: PreyPolicy | str | PathLike | None = None,
        forest_hiding: bool = False,
        **options: Any,
    ) -> None:
        super().__init__(WorldScenario(prey_policy, forest_hiding), **options)


env, parallel_env = pettingzoo_constructors(raw_env)


def vector_env(
    num_envs: int,
    seed: int | None = None,
    prey_policy: PreyPolicy | str | PathLike | None = None,
    forest_hiding: bool = False,
    **options: Any,
) -> MPEVectorEnv:
    """``num_envs`` World worlds stepped with arrays, world ``b`` seeded with ``seed + b``;
    ``options`` are :class:`MPEVectorEnv`'s (``max_cycles``, ``speed_range``)."""
    return MPEVectorEnv(WorldScenario(prey_policy, forest_hiding), num_envs, seed, **options)
