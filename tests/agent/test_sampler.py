import dataclasses

import pytest
import torch

from mcgd_agent.mcgd.config import SamplerSettings
from mcgd_agent.mcgd.learner import MCGDLearner
from mcgd_agent.mcgd.sampler import (
    best_candidates,
    candidate_actions,
    executed_actions,
    initial_nodes,
    sample_actions,
)

from .agent_testing import TINY, random_task, record_adjacencies


def make_learner(config=TINY, num_agents=3):
    task = random_task(num_agents=num_agents)
    return MCGDLearner(config, task, torch.zeros(task.obs_dim), torch.ones(task.obs_dim), 0)


def draw(learner, observations, settings, seed=0):
    stream = torch.Generator().manual_seed(seed)
    return sample_actions(
        learner.ema_denoiser, learner.critics, learner.processes, observations, settings, stream
    )


def observations_of(batch, num_agents=3, seed=0):
    return torch.randn(batch, num_agents, 6, generator=torch.Generator().manual_seed(seed)) * 3


@pytest.mark.parametrize("node_update", ["replace", "ddpm", "ddim"])
@pytest.mark.parametrize("chains", ["per_agent", "shared"])
def test_actions_lie_in_the_action_box(node_update, chains):
    learner = make_learner()
    settings = SamplerSettings(4, node_update, num_candidates=5, chains=chains)
    actions = draw(learner, observations_of(6), settings)
    assert actions.shape == (6, 3, 2)
    assert actions.abs().max() <= 1.0
    assert actions.std() > 0.01


def test_the_same_seed_gives_the_same_actions_and_another_seed_others():
    learner = make_learner()
    settings = SamplerSettings(5, "ddpm", num_candidates=5)
    observations = observations_of(4)
    first, again = draw(learner, observations, settings), draw(learner, observations, settings)
    other = draw(learner, observations, settings, seed=1)
    assert torch.equal(first, again)
    assert (first - other).abs().max() > 1e-4


@pytest.mark.parametrize("sampling_steps", [1, 3, 25])
def test_strided_sampling_calls_the_denoiser_once_per_reverse_step(sampling_steps):
    learner = make_learner()
    calls = record_adjacencies(learner.ema_denoiser)
    actions = draw(learner, observations_of(2), SamplerSettings(sampling_steps))
    assert len(calls) == sampling_steps
    assert actions.abs().max() <= 1.0


def test_edge_slots_start_uniform_and_follow_the_posterior():
    learner = make_learner(num_agents=6)
    calls = record_adjacencies(learner.ema_denoiser)
    draw(learner, observations_of(400, num_agents=6), SamplerSettings(5, chains="shared"))
    # k = 1 slot per agent, uniform over 6 agents: P(i -- j) = 1 - (1 - 1/6)^2 for i != j.
    expected = 1 - (5 / 6) ** 2
    start = calls[0].sum() / (400 * 6 * 5)
    assert abs(start - expected) < 0.01
    assert not torch.equal(calls[0], calls[-1])


def test_without_edge_diffusion_the_chain_keeps_the_knn_graph():
    learner = make_learner(dataclasses.replace(TINY, edge_diffusion=False), num_agents=5)
    calls = record_adjacencies(learner.ema_denoiser)
    observations = observations_of(3, num_agents=5)
    draw(learner, observations, SamplerSettings(4, chains="shared"))
    knn = learner.processes.coordination_graph(observations).symmetric_adjacency
    assert len(calls) == 4 and all(torch.equal(adjacency, knn) for adjacency in calls)


class QuadraticCritics:
    """``Q_i(a) = -|a - target_i|^2``, whatever the observation."""

    def __init__(self, targets):
        self.targets = targets

    def min_q(self, inputs, actions):
        return -(actions - self.targets).square().sum(-1)


def test_each_agent_starts_from_its_best_rated_candidate():
    targets = torch.tensor([[0.5, -0.5], [-0.9, 0.9], [0.0, 0.2]])
    candidates = candidate_actions((4, 200, 3, 2), False, torch.Generator().manual_seed(0))
    best = best_candidates(QuadraticCritics(targets), torch.zeros(4, 3, 1), candidates)
    scores = -(candidates - targets).square().sum(-1)  # (B, N, n)
    expected = candidates.gather(1, scores.argmax(1)[:, None, :, None].expand(-1, 1, -1, 2))
    assert torch.equal(best, expected.squeeze(1))
    assert (best - targets).abs().max() < 0.2
    assert candidates.min() >= -1 and candidates.max() <= 1


def test_discrete_candidates_are_one_hot():
    candidates = candidate_actions((2, 50, 3, 4), True, torch.Generator().manual_seed(0))
    assert torch.equal(candidates.sum(-1), torch.ones(2, 50, 3))
    assert set(candidates.unique().tolist()) == {0.0, 1.0}
    assert len(candidates.argmax(-1).unique()) == 4


def test_per_agent_chains_hold_the_own_candidate_and_noise_elsewhere():
    own = torch.arange(12.0).view(2, 3, 2) + 10
    nodes = initial_nodes(own, "per_agent", torch.Generator().manual_seed(0)).view(2, 3, 3, 2)
    for i in range(3):
        assert torch.equal(nodes[:, i, i], own[:, i])
        others = [j for j in range(3) if j != i]
        assert nodes[:, i, others].abs().max() < 6  # N(0, I) draws, not the candidates
    assert torch.equal(initial_nodes(own, "shared", None), own)


def test_each_agent_executes_its_own_row_of_its_own_chain():
    predicted = torch.arange(2 * 3 * 3 * 2.0).view(2 * 3, 3, 2)
    executed = executed_actions(predicted, batch=2, chains="per_agent")
    per_chain = predicted.view(2, 3, 3, 2)
    for i in range(3):
        assert torch.equal(executed[:, i], per_chain[:, i, i])
    assert torch.equal(executed_actions(predicted, 6, "shared"), predicted)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="node_update"):
        SamplerSettings(5, node_update="euler")
    with pytest.raises(ValueError, match="chains"):
        SamplerSettings(5, chains="all")
    with pytest.raises(ValueError, match="sampling_steps"):
        draw(make_learner(), observations_of(1), SamplerSettings(26))
