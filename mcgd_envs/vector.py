"""The interface of a batch of worlds stepped with arrays, shared by every family.

``mcgd_envs.vector_env(env_id, num_envs, seed)`` returns an object with this interface. Shapes:
``B`` worlds, ``N`` learning agents (in ``possible_agents`` order), every agent with the same
``obs_dim`` and ``act_dim``.

Auto-reset happens in the same step: where a world's episode ended (``terminated | truncated``),
the returned observation is already the first one of its next episode, and
``infos["final_obs"]`` / ``infos["final_state"]`` hold the last observation / state of the
episode that ended (rows of the other worlds are left as they are and carry no meaning).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from gymnasium import spaces


class VectorEnv(Protocol):
    """B worlds of one task, stepped together.

    Attributes:
        num_envs: number of worlds ``B``.
        possible_agents: names of the ``N`` learning agents.
        obs_dim, act_dim, state_dim: per-agent observation, per-agent action and global state sizes.
        single_observation_space: one agent's observation space, ``Box((obs_dim,))``.
        single_action_space: one agent's action space, ``Box(-1, 1, (act_dim,), float32)``.
        np_random: one ``numpy.random.Generator`` per world; world ``b``'s reset noise and its
            attribute draws come from ``np_random[b]``.
        attributes: the physical attributes in force for the coming step (after any auto-reset,
            the new episode's), name -> array with leading dim ``B``
            (``speed`` ``(B, N)`` for MPE; ``power`` ``(B, N)``, ``density`` ``(B,)``,
            ``friction`` ``(B,)`` for MuJoCo, all multipliers of the standard value).
    """

    num_envs: int
    possible_agents: tuple[str, ...]
    obs_dim: int
    act_dim: int
    state_dim: int
    single_observation_space: spaces.Box
    single_action_space: spaces.Box
    np_random: list[np.random.Generator]

    @property
    def attributes(self) -> dict[str, np.ndarray]: ...

    def set_attributes(self, worlds: np.ndarray, **values: np.ndarray) -> None:
        """Sets attributes of the worlds ``worlds`` (int indices, shape ``(W,)``); each value
        has shape ``(W, N)`` for per-agent attributes or ``(W,)`` for world ones."""

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every world. Returns ``obs: float32 (B, N, obs_dim)`` and infos."""

    def step(
        self, actions: np.ndarray, hold: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every world with ``actions: (B, N, act_dim)`` in ``[-1, 1]``.

        ``hold``, ``bool (B,)``: worlds that stay where they are this step (their actions are
        ignored; they neither move, count the step, end, nor draw from their generators, and
        their rewards are 0), as Gymnasium's next-step autoreset needs for a world that ended
        on the step before (:class:`mcgd_envs.gymnasium_vector.JointVectorEnv`).

        Returns ``obs (B, N, obs_dim)``, ``rewards float32 (B, N)``, ``terminated bool (B,)``,
        ``truncated bool (B,)`` and infos (``final_obs``, ``final_state``, ``attributes``).
        """

    def state(self) -> np.ndarray:
        """Global states, ``(B, state_dim)``."""


def checked_hold(hold: np.ndarray | None, num_envs: int) -> np.ndarray:
    """``hold`` of :meth:`VectorEnv.step` as ``bool (B,)`` (``None``: no world is held).

    Raises:
        ValueError: ``hold`` is not ``B`` booleans.
    """
    if hold is None:
        return np.zeros(num_envs, dtype=bool)
    held = np.asarray(hold)
    if held.shape != (num_envs,) or held.dtype != np.bool_:
        raise ValueError(
            f"hold must be a bool array of shape ({num_envs},), one entry per world; got "
            f"{held.dtype} {held.shape}."
        )
    return held
