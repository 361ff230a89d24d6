"""Replaying stored episodes in the environment: the check that a file is what its env makes.

Episode ``e`` is replayed by resetting a single env (the file's id and keyword arguments, shift
included) with the stored seed and stepping it with the stored actions.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

import mcgd_envs
from data_tools.loading.dataset import OfflineDataset


def replay_difference(dataset: OfflineDataset, episode: int) -> dict[str, float]:
    """Largest absolute differences between the stored and the replayed episode ``episode``:
    ``{"observations": ..., "rewards": ..., "final_observations": ...}``."""
    seed = int(dataset.episodes.seed[episode])
    if seed < 0:
        raise ValueError(f"episode {episode} has no stored seed (-1); it cannot be replayed.")
    start = int(dataset.episodes.start[episode])
    length = int(dataset.episodes.length[episode])
    env = mcgd_envs.make_parallel(dataset.env_id, **dataset.env_kwargs)
    agents = env.possible_agents
    observations, _ = env.reset(seed=seed)
    replayed_obs, replayed_rewards = [], []
    for t in range(start, start + length):
        replayed_obs.append(np.stack([observations[a] for a in agents]))
        actions = dict(zip(agents, dataset.actions[t]))
        observations, rewards, *_ = env.step(actions)
        replayed_rewards.append([rewards[a] for a in agents])
    final = np.stack([observations[a] for a in agents])
    stored = slice(start, start + length)
    return {
        "observations": _max_abs(dataset.observations[stored], replayed_obs),
        "rewards": _max_abs(dataset.rewards[stored], replayed_rewards),
        "final_observations": _max_abs(dataset.episodes.final_observations[episode], final),
    }


def replay_all(dataset: OfflineDataset, episodes: Iterable[int] | None = None) -> float:
    """The largest difference of any replayed quantity over ``episodes`` (default: all)."""
    chosen = range(dataset.num_episodes) if episodes is None else episodes
    return max(max(replay_difference(dataset, e).values()) for e in chosen)


def _max_abs(stored: np.ndarray, replayed) -> float:
    return float(
        np.max(
            np.abs(
                np.asarray(stored, np.float64)
                - np.asarray(np.asarray(replayed, dtype=np.float32), np.float64)
            )
        )
    )
