"""Checking that data fits the environment it names: a registered id, and that environment's
agent count and per-agent observation, action and state sizes.

A dataset that does not fit its environment would load and train, and fail only when the
policy first acts in the environment; :func:`check_fits_env` refuses it up front:

>>> check_fits_env("spread.h5", "mcgd/Spread-v0", {}, num_agents=3, obs_dim=17, act_dim=2,
...                state_dim=51, fix="Regenerate it.")  # doctest: +SKIP
EnvMismatchError: 'spread.h5' has observations of 17 per agent where mcgd/Spread-v0 observes 18,
states of 51 values where mcgd/Spread-v0's state has 54. Regenerate it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from typing import Any

from data_tools.file_format.errors import EnvMismatchError
from mcgd_envs.policies import EnvInfo
from mcgd_envs.registry import UnknownEnvironmentError

_SIZES: dict[tuple[str, str], EnvInfo] = {}
"""(env id, env_kwargs as sorted JSON) -> the sizes read off the env (built once per process)."""


def env_sizes(
    path: str | os.PathLike, env_id: str, env_kwargs: Mapping[str, Any], fix: str
) -> EnvInfo:
    """The sizes of ``env_id`` built with ``env_kwargs``, as the data at ``path`` names them.

    Raises:
        EnvMismatchError: ``env_id`` is not registered, or does not take ``env_kwargs``.
    """
    key = (env_id, json.dumps(env_kwargs, sort_keys=True, default=repr))
    if key not in _SIZES:
        try:
            _SIZES[key] = EnvInfo.of(env_id, **env_kwargs)
        except UnknownEnvironmentError as error:
            raise EnvMismatchError(
                path, f"names an environment this suite does not have: {error} {fix}"
            ) from None
        except (TypeError, ValueError) as error:
            raise EnvMismatchError(
                path,
                f"names {env_id} with env_kwargs {dict(env_kwargs)} it cannot be built with "
                f"({error}). {fix}",
            ) from None
    return _SIZES[key]


def check_fits_env(
    path: str | os.PathLike,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    *,
    num_agents: int,
    obs_dim: int,
    act_dim: int,
    state_dim: int,
    fix: str,
) -> None:
    """Refuses data at ``path`` whose sizes are not those of ``env_id`` (with ``env_kwargs``).

    Args:
        path: the file or folder the data comes from, for the message.
        env_id, env_kwargs: the environment the data names.
        num_agents, obs_dim, act_dim, state_dim: the data's agent count, per-agent observation
            and action sizes, and global state size.
        fix: what to do, ending the message (e.g. ``"Regenerate it with 'mcgd data generate'."``).

    Raises:
        EnvMismatchError: ``env_id`` is unknown, or a size differs (all differing sizes named).
    """
    env = env_sizes(path, env_id, env_kwargs, fix)
    problems = []
    if num_agents != len(env.agents):
        problems.append(f"{num_agents} agents where {env_id} has {len(env.agents)}")
    if obs_dim != env.obs_dim:
        problems.append(
            f"observations of {obs_dim} per agent where {env_id} observes {env.obs_dim}"
        )
    if act_dim != env.act_dim:
        problems.append(f"actions of {act_dim} per agent where {env_id} takes {env.act_dim}")
    if state_dim != env.state_dim:
        problems.append(f"states of {state_dim} values where {env_id}'s state has {env.state_dim}")
    if problems:
        raise EnvMismatchError(path, f"has {', '.join(problems)}. {fix}")
