"""The episode table: where each episode lies in the transition arrays, and what follows its
last step. It defines how next observations are derived without storing them.

Transition ``t`` of episode ``e`` (``start[e] <= t < start[e] + length[e]``) is followed by
transition ``t + 1`` of the same episode, except the episode's last one, which is followed by
``final_observations[e]`` / ``final_states[e]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from data_tools.file_format.checks import episode_ends


@dataclass(frozen=True)
class EpisodeTable:
    """Per-episode arrays, ``E`` episodes over ``T`` transitions.

    Attributes:
        start: int64 ``(E,)``, index of each episode's first transition.
        length: int64 ``(E,)``, transitions per episode.
        seed: int64 ``(E,)``, the reset seed reproducing each episode; ``-1`` if unknown.
        returns: float64 ``(E,)``, sum of team rewards.
        agent_returns: float64 ``(E, N)``, sum of each agent's rewards.
        final_observations: float32 ``(E, N, obs_dim)``, observation after the last step.
        final_states: float32 ``(E, state_dim)``, state after the last step.
        shift: per-episode shift metadata, name -> ``(E, ...)``.
    """

    start: np.ndarray
    length: np.ndarray
    seed: np.ndarray
    returns: np.ndarray
    agent_returns: np.ndarray
    final_observations: np.ndarray
    final_states: np.ndarray
    shift: Mapping[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.start)

    @cached_property
    def ends(self) -> np.ndarray:
        """Index of each episode's last transition, int64 ``(E,)``."""
        return episode_ends(self.start, self.length)

    def episode_of(self, indices: np.ndarray) -> np.ndarray:
        """The episode holding each transition index, int64 of the shape of ``indices``."""
        return np.searchsorted(self.start, indices, side="right") - 1

    @cached_property
    def following(self) -> np.ndarray:
        """int64 ``(T,)``: ``t + 1`` inside an episode, ``t`` itself at an episode's last step."""
        following = np.arange(1, int(self.ends[-1]) + 2, dtype=np.int64)
        following[self.ends] = self.ends
        return following

    def successors(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What follows each transition.

        Args:
            indices: int ``(K,)`` transition indices.

        Returns:
            ``(following, is_last, last_episode)``: ``following`` int64 ``(K,)`` is
            ``indices + 1`` inside an episode and ``indices`` itself at an episode's last step
            (a valid row to read and then overwrite); ``is_last`` bool ``(K,)`` marks those last
            steps; ``last_episode`` int64 ``(is_last.sum(),)`` is the episode of each of them,
            whose successor is ``final_observations[last_episode]``.
        """
        following = self.following[indices]
        is_last = following == indices
        return following, is_last, self.episode_of(indices[is_last])
