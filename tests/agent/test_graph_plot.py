import dataclasses
import doctest
import struct

import numpy as np
import pytest
import torch

from mcgd_agent.mcgd.learner import MCGDLearner
from mcgd_agent.mcgd.sampler import ChainTrace, sample_actions
from mcgd_agent.pictures import graph_plot
from mcgd_agent.pictures.graph_plot import chosen_steps, plot_graph_episode
from mcgd_agent.pictures.graph_trace import GraphEpisode, record_graph_episode, traced_actions
from mcgd_envs.policies import EnvInfo

from .agent_testing import TINY, record_adjacencies

SPREAD = EnvInfo.of("mcgd/Spread-v0")
CHEETAH = EnvInfo.of("mcgd/HalfCheetah-2x3-v0")
FAST = dataclasses.replace(TINY, sampling_steps=1, num_candidates=1)
"""One denoiser call per decision: a 1000-step MuJoCo episode in about a second."""


def make_policy(config=TINY, task=SPREAD, seed=0):
    zeros, ones = torch.zeros(task.obs_dim), torch.ones(task.obs_dim)
    return MCGDLearner(config, task, zeros, ones, 0).make_policy(seed)


def observations_of(batch, seed=0):
    return torch.randn(batch, 3, 18, generator=torch.Generator().manual_seed(seed))


def sample(policy, observations, seed, trace=None, chains="shared"):
    settings = dataclasses.replace(policy.settings, chains=chains)
    stream = torch.Generator().manual_seed(seed)
    return sample_actions(
        policy.denoiser, policy.critics, policy.processes, observations, settings, stream,
        trace=trace,
    )  # fmt: skip


def png_size(path):
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", header[16:24])


@pytest.mark.parametrize("chains", ["shared", "per_agent"])
def test_a_trace_leaves_the_actions_bit_identical(chains):
    policy, observations = make_policy(), observations_of(4)
    traced = sample(policy, observations, seed=5, trace=ChainTrace(), chains=chains)
    assert torch.equal(traced, sample(policy, observations, seed=5, chains=chains))


def test_the_trace_holds_the_graph_the_last_denoiser_call_read():
    policy, observations, trace = make_policy(), observations_of(8), ChainTrace()
    calls = record_adjacencies(policy.denoiser)
    sample(policy, observations, seed=1, trace=trace)
    assert len(calls) == TINY.sampling_steps
    assert torch.equal(trace.adjacency, calls[-1])
    assert not torch.equal(calls[0], calls[-1])
    assert torch.allclose(trace.edge_probabilities.sum(-1), torch.ones(8, 3))
    assert trace.edge_probabilities.diagonal(dim1=1, dim2=2).abs().max() == 0


def test_without_edge_diffusion_the_traced_graph_is_the_knn_graph():
    policy, observations, trace = make_policy(dataclasses.replace(TINY, edge_diffusion=False)), \
        observations_of(6), ChainTrace()  # fmt: skip
    sample(policy, observations, seed=0, trace=trace)
    knn = policy.processes.coordination_graph(observations).symmetric_adjacency
    assert torch.equal(trace.adjacency, knn)
    assert torch.equal(trace.graph.symmetric_adjacency, knn)


def test_per_agent_chains_give_the_share_of_chains_holding_each_edge():
    policy, observations, trace = make_policy(), observations_of(2), ChainTrace()
    sample(policy, observations, seed=0, trace=trace, chains="per_agent")
    assert trace.adjacency.shape == (6, 3, 3)
    chains = trace.adjacency
    shares = trace.per_environment(chains)
    assert torch.allclose(shares[0], (chains[0] + chains[1] + chains[2]) / 3)
    assert torch.allclose(shares[1], (chains[3] + chains[4] + chains[5]) / 3)
    assert torch.allclose(shares * 3, (shares * 3).round())


def test_an_empty_trace_refuses_to_report():
    with pytest.raises(ValueError, match="trace is empty"):
        ChainTrace().per_environment(torch.zeros(1, 3, 3))


def test_traced_actions_are_the_policys_actions_for_the_same_seed():
    policy, observations = make_policy(seed=3), observations_of(5).numpy()
    expected = policy.act(observations)
    policy.reset()
    assert np.array_equal(traced_actions(policy, observations, ChainTrace()), expected)


def test_a_recorded_spread_episode_keeps_every_decisions_graph():
    episode = record_graph_episode(make_policy(), "mcgd/Spread-v0", seed=2)
    again = record_graph_episode(make_policy(), "mcgd/Spread-v0", seed=2)
    assert episode.adjacency.shape == episode.knn_adjacency.shape == (25, 3, 3)
    assert episode.positions.shape == (26, 6, 2)
    assert np.array_equal(episode.adjacency, episode.adjacency.transpose(0, 2, 1))
    assert set(np.unique(episode.adjacency).tolist()) <= {0.0, 1.0}
    assert np.allclose(episode.edge_probabilities.sum(-1), 1.0, atol=1e-6)
    assert np.array_equal(episode.adjacency, again.adjacency)
    assert np.array_equal(episode.positions, again.positions)


def test_a_dropout_episode_without_edge_diffusion_decides_on_the_knn_graph():
    policy = make_policy(dataclasses.replace(TINY, edge_diffusion=False))
    options = {"agent": "agent_0", "dropout_step": 3}
    episode = record_graph_episode(policy, "mcgd/Spread-v0", 0, "dropout", options)
    assert np.array_equal(episode.adjacency, episode.knn_adjacency)
    assert episode.report["dropout_agent"] == "agent_0"
    assert np.array_equal(episode.positions[4:, 0], np.repeat(episode.positions[3:4, 0], 22, 0))


def test_a_mujoco_episode_is_recorded_without_positions():
    episode = record_graph_episode(make_policy(FAST, CHEETAH), "mcgd/HalfCheetah-2x3-v0", 0)
    assert episode.adjacency.shape == (1000, 2, 2)
    assert episode.positions is None and episode.world is None
    # two agents, one neighbour each: every k-NN graph is the single edge 0 -- 1
    assert np.array_equal(episode.knn_adjacency, np.tile([[0.0, 1.0], [1.0, 0.0]], (1000, 1, 1)))


def test_chosen_steps_are_evenly_spaced_from_first_to_last():
    assert chosen_steps(25, 6).tolist() == [0, 5, 10, 14, 19, 24]
    assert chosen_steps(1000, 3).tolist() == [0, 500, 999]
    assert chosen_steps(4, 6).tolist() == [0, 1, 2, 3]
    with pytest.raises(ValueError, match="at least 1"):
        chosen_steps(25, 0)


def test_an_mpe_picture_has_a_learned_and_a_knn_row(tmp_path):
    episode = record_graph_episode(make_policy(), "mcgd/Spread-v0", seed=0)
    path = plot_graph_episode(episode, tmp_path / "graph.png", num_steps=6)
    assert png_size(path) == (round(2.4 * 6 * 110), round((2.4 * 2 + 0.5) * 110))  # 1584 x 583


def test_a_mujoco_picture_has_three_rows_of_heat_maps(tmp_path):
    eye = np.tile(np.eye(2), (10, 1, 1))
    episode = GraphEpisode("mcgd/HalfCheetah-2x3-v0", "attribute", 0, 1 - eye, 1 - eye, 1 - eye)
    path = plot_graph_episode(episode, tmp_path / "graph.png", num_steps=4)
    assert png_size(path) == (round(2.4 * 4 * 110), round((2.4 * 3 + 0.5) * 110))  # 1056 x 847


def test_the_docstring_examples_hold():
    result = doctest.testmod(graph_plot, raise_on_error=False)
    assert result.attempted > 0 and result.failed == 0
