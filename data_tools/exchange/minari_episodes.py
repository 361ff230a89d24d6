"""A dataset file's episodes as Minari episodes of the joint view (``gymnasium.make(env_id)``).

Episode ``e`` of length ``L`` becomes a Minari episode with Minari's own layout (``L + 1``
observations and infos, the first from the reset; ``L`` of everything else):

* ``observations``: dict agent name -> ``(L + 1, obs_dim)`` in the dtype of the joint view's
  observation space, the file's observations then the episode's final observation; the file's
  agent axis is taken in the env's ``possible_agents`` order;
* ``actions``: float32 ``(L, N * act_dim)``, the agents' actions concatenated in that order (the
  joint view's action);
* ``rewards``: float64 ``(L,)``, the team rewards (the joint view's reward, the mean of the
  agents' rewards), so an episode's sum is the file's ``episodes/return``;
* ``terminations``, ``truncations``: bool ``(L,)``;
* ``infos``, row 0 for the reset and row ``k`` after step ``k - 1``, as ``DataCollector`` records
  them:

  - ``rewards``: dict agent name -> float64 ``(L + 1,)``, each agent's reward (0 at reset),
    as the joint view's ``info["rewards"]``;
  - ``state``: float32 ``(L + 1, state_dim)``, the global state (the joint view's
    ``info["state"]``): the file's states then the final state;
  - ``attributes``: name -> float32 ``(L + 1, ...)``, the attributes in force for the coming
    step; the last row repeats the last step's (the file keeps none after an episode's end);
  - ``shift`` (files with shift records): name -> ``(L + 1, ...)``, the file's per-episode
    record ``episodes/shift/<name>`` (``from_step``, ``dropout_agent_index``,
    ``dropout_joint_index``) repeated on every row;

* ``seed``: the file's reset seed of the episode (none where it is unknown).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces

from data_tools.loading.dataset import OfflineDataset

if TYPE_CHECKING:
    from minari.data_collector import EpisodeBuffer


def episode_buffers(
    dataset: OfflineDataset, observation_space: spaces.Dict, episodes: range
) -> list[EpisodeBuffer]:
    """Minari episode buffers of the ``episodes`` of an in-memory dataset.

    Args:
        dataset: the loaded file.
        observation_space: the joint view's observation space, ``Dict`` keyed by agent name.
        episodes: the episode indices.
    """
    return [_episode_buffer(dataset, observation_space, episode) for episode in episodes]


def _episode_buffer(dataset: OfflineDataset, space: spaces.Dict, episode: int) -> EpisodeBuffer:
    from minari.data_collector import EpisodeBuffer

    rows = _rows(dataset, episode)
    return EpisodeBuffer(
        id=episode,
        seed=_seed(dataset.episodes.seed[episode]),
        observations=_observations(dataset, episode, rows, space),
        actions=dataset.actions[rows].reshape(rows.stop - rows.start, -1),
        rewards=dataset.team_rewards[rows].astype(np.float64),
        terminations=dataset.terminations[rows],
        truncations=dataset.truncations[rows],
        infos=_infos(dataset, episode, rows, list(space.spaces)),
    )


def _rows(dataset: OfflineDataset, episode: int) -> slice:
    start = int(dataset.episodes.start[episode])
    return slice(start, start + int(dataset.episodes.length[episode]))


def _seed(seed: np.integer) -> int | None:
    return None if seed < 0 else int(seed)


def _observations(
    dataset: OfflineDataset, episode: int, rows: slice, space: spaces.Dict
) -> dict[str, np.ndarray]:
    observations = _appended(
        dataset.observations[rows], dataset.episodes.final_observations[episode]
    )
    return {
        agent: observations[:, index].astype(agent_space.dtype)
        for index, (agent, agent_space) in enumerate(space.spaces.items())
    }


def _infos(dataset: OfflineDataset, episode: int, rows: slice, agents: Sequence[str]) -> dict:
    length = rows.stop - rows.start
    rewards = np.concatenate([np.zeros((1, len(agents))), dataset.rewards[rows]])
    infos = {
        "rewards": {agent: rewards[:, index] for index, agent in enumerate(agents)},
        "state": _appended(dataset.states[rows], dataset.episodes.final_states[episode]),
        "attributes": {
            name: _appended(values[rows], values[rows.stop - 1])
            for name, values in dataset.attributes.items()
        },
    }
    if dataset.episodes.shift:
        infos["shift"] = {
            name: np.repeat(values[episode : episode + 1], length + 1, axis=0)
            for name, values in dataset.episodes.shift.items()
        }
    return infos


def _appended(rows: np.ndarray, row: np.ndarray) -> np.ndarray:
    """``rows (L, ...)`` then ``row (...)``: ``(L + 1, ...)``."""
    return np.concatenate([rows, row[None]])
