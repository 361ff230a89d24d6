"""Tag (``mcgd/Tag-v0``): OMAR's predator-prey, 3 learning predators and a scripted prey.

| | |
|---|---|
| Agents | ``predator_0``, ``predator_1``, ``predator_2`` |
| Action | ``Box(-1, 1, (2,), float32)``: force ``9 * speed * a``, max speed ``1.0 * speed`` |
| Observation | ``Box(-inf, inf, (16,), float32)`` |
| State | ``(48,)``: the three observations concatenated |
| Episode | 25 steps (``max_cycles``), truncation only |

Entities: predators (radius 0.075), the prey (radius 0.05, force ``16 * a``, max speed 1.3),
2 obstacles (radius 0.2). Observation of a predator: own velocity, own position, offsets to
the 2 obstacles, offsets to the other 2 predators and to the prey, the prey's velocity.

Reward (the same for every predator): ``-0.1 * sum_i |p_i - p_prey| + 10 * (predators
touching the prey)``. The prey's own reward (``+0.1 * sum`` of distances, ``-10`` per touch,
minus OMAR's bound penalty per axis) is reported in ``infos[agent]["prey_reward"]``.

The prey acts on its own 14-dim observation (own velocity, own position, obstacle offsets,
predator offsets) through ``prey_policy`` (:mod:`mcgd_envs.mpe.prey`): by default
``"still"``, a prey that applies no force (the stand-in for OMAR's prey, whose statistics it
reproduces); ``"evader"``, the much harder scripted evader; a path to OMAR's
``pretrained_adv_model.pt``; or any callable ``(B, 14) -> (B, 2)``. Reset: agents ``U(-1, 1)``,
obstacles ``U(-0.9, 0.9)``, then the predators' speed multipliers ``U(speed_range)``.

>>> from mcgd_envs.mpe import tag_v0
>>> env = tag_v0.parallel_env()
>>> observations, infos = env.reset(seed=0)

Arguments: ``max_cycles=25``, ``speed_range=(0.8, 1.0)``, ``prey_policy=None``,
``render_mode=None | "human" | "rgb_array"``.
"""

from __future__ import annotations

from os import PathLike
from typing import Any

from mcgd_envs.mpe.parallel import MPEParallelEnv, pettingzoo_constructors, task_metadata
from mcgd_envs.mpe.prey import PreyPolicy
from mcgd_envs.mpe.tag import TagScenario
from mcgd_envs.mpe.vector import MPEVectorEnv


class raw_env(MPEParallelEnv):  # noqa: N801  (PettingZoo's name for the base class)
    """Tag through PettingZoo's parallel API; ``options`` are :class:`MPEParallelEnv`'s
    (``max_cycles``, ``speed_range``, ``render_mode``)."""

    metadata = task_metadata("tag_v0")

    def __init__(
        self,
        prey_policy: PreyPolicy | str | PathLike | None = None,
        **options: Any,
    ) -> None:
        super().__init__(TagScenario(prey_policy), **options)


env, parallel_env = pettingzoo_constructors(raw_env)


def vector_env(
    num_envs: int,
    seed: int | None = None,
    prey_policy: PreyPolicy | str | PathLike | None = None,
    **options: Any,
) -> MPEVectorEnv:
    """``num_envs`` Tag worlds stepped with arrays, world ``b`` seeded with ``seed + b``;
    ``options`` are :class:`MPEVectorEnv`'s (``max_cycles``, ``speed_range``)."""
    return MPEVectorEnv(TagScenario(prey_policy), num_envs, seed, **options)
