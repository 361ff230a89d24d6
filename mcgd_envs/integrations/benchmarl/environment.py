"""A suite environment as the TorchRL env BenchMARL trains on."""

from __future__ import annotations

from benchmarl.utils import DEVICE_TYPING
from torchrl.envs import DoubleToFloat, EnvBase, PettingZooWrapper, TransformedEnv

import mcgd_envs
from mcgd_envs.integrations.benchmarl.config import McgdTaskConfig

GROUP = "agents"
"""The one agent group: every agent of an id, in ``possible_agents`` order."""


def torchrl_env(
    env_id: str, config: McgdTaskConfig, seed: int | None, device: DEVICE_TYPING
) -> EnvBase:
    """``env_id`` under ``config``, wrapped by TorchRL's ``PettingZooWrapper``.

    With ``N`` agents, the env reads and writes, in float32 whatever the world computes in:

    * ``("agents", "observation")`` ``(N, obs_dim)``, ``("agents", "action")`` ``(N, act_dim)``
      in ``[-1, 1]``, ``("agents", "reward")`` ``(N, 1)``;
    * ``"state"`` ``(state_dim,)``, the env's global state, which centralised critics read;
    * ``("agents", "info", key)`` ``(N, *shape)`` for every key of the env's flat infos
      (``info_format="flat"``: attributes in force and the episode's shift, numbers only).

    MuJoCo worlds observe in float64; ``DoubleToFloat`` casts their observations and state to
    float32 at the TorchRL boundary, so the world itself computes as it does everywhere else in
    the suite while BenchMARL's float32 networks take its tensors.

    Args:
        env_id: a base id, e.g. ``"mcgd/Spread-v0"``.
        config: the task's episode length and shift.
        seed: seed of the first reset; ``None`` draws one.
        device: where the env's tensors live (e.g. ``"cpu"``).
    """
    parallel = mcgd_envs.make_parallel(env_id, info_format="flat", **config.make_parallel_kwargs())
    wrapped = PettingZooWrapper(
        parallel,
        return_state=True,
        group_map={GROUP: list(parallel.possible_agents)},
        seed=seed,
        device=device,
    )
    return TransformedEnv(wrapped, DoubleToFloat())
