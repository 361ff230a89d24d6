"""Running whole episodes on a batch of worlds: the loop shared by training-time evaluation,
dataset generation checks and the evaluation harness."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mcgd_envs.vector import VectorEnv

ActFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``act(observations (B, N, obs_dim), states (B, state_dim)) -> actions (B, N, act_dim)``."""


@dataclass(frozen=True)
class EpisodeResults:
    """One finished episode per world.

    Attributes:
        returns: ``(B,)`` team return, the sum over steps of the mean of the agents' rewards.
        agent_returns: ``(B, N)`` each agent's own return.
        lengths: ``(B,)`` steps until termination or truncation.
    """

    returns: np.ndarray
    agent_returns: np.ndarray
    lengths: np.ndarray


def run_episodes(env: VectorEnv, act: ActFunction, seed: int | None) -> EpisodeResults:
    """Plays exactly one episode in every world of ``env`` and returns their results.

    Worlds whose episode has ended keep being stepped (the batch moves together) but nothing
    after their first end is counted. World ``b``'s episode is the one reset with ``seed + b``.
    """
    observations, _ = env.reset(seed=seed)
    agent_returns = np.zeros((env.num_envs, len(env.possible_agents)))
    lengths = np.zeros(env.num_envs, dtype=np.int64)
    running = np.ones(env.num_envs, dtype=bool)
    while running.any():
        actions = act(observations, env.state())
        observations, rewards, terminated, truncated, _ = env.step(actions)
        agent_returns[running] += rewards[running]
        lengths[running] += 1
        running &= ~(terminated | truncated)
    return EpisodeResults(agent_returns.mean(axis=1), agent_returns, lengths)


def uniform_random_policy(act_dim: int, seed: int) -> ActFunction:
    """Uniform random actions in ``[-1, 1]``, drawn from a generator seeded with ``seed``."""
    rng = np.random.default_rng(seed)
    return lambda observations, states: rng.uniform(-1, 1, (*observations.shape[:2], act_dim))
