"""Spread (``mcgd/Spread-v0``): OMAR's cooperative navigation, 3 agents and 3 landmarks.

| | |
|---|---|
| Agents | ``agent_0``, ``agent_1``, ``agent_2`` |
| Action | ``Box(-1, 1, (2,), float32)``: force direction and strength (force ``5 * speed * a``) |
| Observation | ``Box(-inf, inf, (18,), float32)`` |
| State | ``(54,)``: the three observations concatenated |
| Episode | 25 steps (``max_cycles``), truncation only |

Observation of agent i: own velocity (2), own position (2), offsets to landmarks 0-2 (6),
offsets to the two other agents in index order (4), 4 zeros (OMAR's silent communication).

Reward of agent i: ``sum_l min(1 / d_l, 10) - 5 * (agents touching i)``, ``d_l`` the distance
from landmark l to its nearest agent; agents (radius 0.15) touch below a centre distance of
0.3. Landmarks (radius 0.05) do not collide. Reset: all positions ``U(-1, 1)``, then every
agent's speed multiplier ``U(speed_range)``.

Physics: dt 0.1, damping 0.25, soft contacts, velocity-first integration
(:mod:`mcgd_envs.mpe.physics`); agents have no speed limit, so ``speed`` scales the force only
and ``speed = 0`` freezes the agent.

>>> from mcgd_envs.mpe import spread_v0
>>> env = spread_v0.parallel_env()
>>> observations, infos = env.reset(seed=0)

Arguments: ``max_cycles=25``, ``speed_range=(0.8, 1.0)``,
``render_mode=None | "human" | "rgb_array"``.
"""

from __future__ import annotations

from typing import Any

from mcgd_envs.mpe.parallel import MPEParallelEnv, pettingzoo_constructors, task_metadata
from mcgd_envs.mpe.spread import SpreadScenario
from mcgd_envs.mpe.vector import MPEVectorEnv


class raw_env(MPEParallelEnv):  # noqa: N801  (PettingZoo's name for the base class)
    """Spread through PettingZoo's parallel API; ``options`` are :class:`MPEParallelEnv`'s
    (``max_cycles``, ``speed_range``, ``render_mode``)."""

    metadata = task_metadata("spread_v0")

    def __init__(
        self,
        **options: Any,
    ) -> None:
        super().__init__(SpreadScenario(), **options)


env, parallel_env = pettingzoo_constructors(raw_env)


def vector_env(
    num_envs: int,
    seed: int | None = None,
    **options: Any,
) -> MPEVectorEnv:
    """``num_envs`` Spread worlds stepped with arrays, world ``b`` seeded with ``seed + b``;
    ``options`` are :class:`MPEVectorEnv`'s (``max_cycles``, ``speed_range``)."""
    return MPEVectorEnv(SpreadScenario(), num_envs, seed, **options)
