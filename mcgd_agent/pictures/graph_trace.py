"""The coordination graphs an MCGD policy decides on, step by step over one episode.

At every step the policy runs its reverse chain (:func:`mcgd_agent.mcgd.sampler.sample_actions`)
with a :class:`~mcgd_agent.mcgd.sampler.ChainTrace`, which keeps the graph of the denoiser call
whose prediction is executed: the sampled edge slots' symmetric adjacency and the edge probabilities
``p_hat``; beside them, the k-NN graph of the observations. The actions are exactly those of
``policy.act_batch`` from the same seed.

>>> episode = record_graph_episode(policy, "mcgd/Spread-v0", seed=0)  # doctest: +SKIP
>>> episode.adjacency.shape  # (steps, agents, agents)  # doctest: +SKIP
(25, 3, 3)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from mcgd_agent.mcgd.policy import MCGDPolicy
from mcgd_agent.mcgd.sampler import ChainTrace, sample_actions
from mcgd_envs.registry import spec, vector_env
from mcgd_envs.rollout import run_episodes
from mcgd_envs.trajectory_plot import record_episode


@dataclass(frozen=True)
class GraphEpisode:
    """One episode's decisions and the graphs behind them (``T`` steps, ``n`` agents).

    Attributes:
        env_id: the environment played.
        shift: ``"none"``, ``"attribute"`` or ``"dropout"``.
        seed: the seed of the environment and the policy.
        adjacency: float ``(T, n, n)``, symmetric: the learned graph each decision used (with
            per-agent chains, the share of the agents' chains holding each edge).
        edge_probabilities: float ``(T, n, n)``: the last denoiser call's ``p_hat`` (row ``i``:
            where a slot of agent ``i`` points; per-agent chains averaged).
        knn_adjacency: float ``(T, n, n)``: the symmetric k-NN graph of the step's observations.
        positions: float ``(T + 1, E, 2)``, every entity's position (MPE), else ``None``.
        report: the shift report of the episode (MPE), else ``{}``.
        world: the raw MPE environment (sizes, colours), else ``None``.
    """

    env_id: str
    shift: str
    seed: int
    adjacency: np.ndarray
    edge_probabilities: np.ndarray
    knn_adjacency: np.ndarray
    positions: np.ndarray | None = None
    report: dict | None = None
    world: Any = None


def traced_actions(policy: MCGDPolicy, observations: np.ndarray, trace: ChainTrace) -> np.ndarray:
    """``policy.act_batch(observations)``, filling ``trace`` with the graph of the decision.

    Args:
        policy: an MCGD policy; its random stream moves as ``act_batch`` moves it.
        observations: float ``(B, N, obs_dim)``.
        trace: receives the graphs (see :class:`~mcgd_agent.mcgd.sampler.ChainTrace`).

    Returns:
        float32 ``(B, N, act_dim)``, equal to what ``act_batch`` returns from the same state.
    """
    with torch.inference_mode():
        actions = sample_actions(
            policy.denoiser,
            policy.critics,
            policy.processes,
            torch.from_numpy(np.asarray(observations, dtype=np.float32)),
            policy.settings,
            policy.generator,
            policy.config.discrete_actions,
            trace=trace,
        )
    return actions.numpy()


class GraphRecorder:
    """An ``act(observations, states)`` function (:data:`mcgd_envs.rollout.ActFunction`) that
    acts with an MCGD policy in one world and keeps every decision's graphs.

    Args:
        policy: the MCGD policy.
    """

    def __init__(self, policy: MCGDPolicy) -> None:
        self.policy = policy
        self.adjacency: list[np.ndarray] = []
        self.edge_probabilities: list[np.ndarray] = []
        self.knn_adjacency: list[np.ndarray] = []

    def __call__(self, observations: np.ndarray, states: np.ndarray | None = None) -> np.ndarray:
        """Actions ``(1, N, act_dim)`` for ``observations (1, N, obs_dim)``; ``states`` unused."""
        if len(observations) != 1:
            raise ValueError(f"GraphRecorder acts in one world, got {len(observations)}.")
        trace = ChainTrace()
        actions = traced_actions(self.policy, observations, trace)
        self.adjacency.append(trace.per_environment(trace.adjacency)[0].numpy())
        self.edge_probabilities.append(trace.per_environment(trace.edge_probabilities)[0].numpy())
        self.knn_adjacency.append(trace.graph.symmetric_adjacency[0].numpy())
        return actions


def record_graph_episode(
    policy: MCGDPolicy,
    env_id: str,
    seed: int,
    shift: str = "none",
    shift_options: dict | None = None,
) -> GraphEpisode:
    """Plays one episode of ``env_id`` (under ``shift``) with ``policy`` reset to ``seed``.

    Args:
        policy: the MCGD policy; its agents and sizes must match the environment's.
        env_id: a registered id; MPE episodes also keep the entities' positions.
        seed: the environment's reset seed and the policy's seed.
        shift: ``"none"``, ``"attribute"`` or ``"dropout"``.
        shift_options: the shift wrapper's keyword arguments.

    Returns:
        the episode's graphs (see :class:`GraphEpisode`).
    """
    policy.reset(seed=seed)
    recorder = GraphRecorder(policy)
    positions, report, world = None, {}, None
    if spec(env_id).family == "mpe":
        positions, report, world = record_episode(env_id, recorder, seed, shift, shift_options)
    else:
        options = shift_options if shift != "none" else None
        env = vector_env(env_id, 1, seed=seed, shift=shift, shift_options=options)
        try:
            run_episodes(env, recorder, seed=seed)
        finally:
            env.close()
    return GraphEpisode(
        env_id,
        shift,
        seed,
        np.stack(recorder.adjacency),
        np.stack(recorder.edge_probabilities),
        np.stack(recorder.knn_adjacency),
        positions,
        report,
        world,
    )
