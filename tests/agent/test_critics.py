import numpy as np
import torch

from mcgd_agent.diffusion.graph import nearest_neighbours
from mcgd_agent.networks.critics import AgentCritics, neighbourhood_mean, td_target
from mcgd_agent.networks.normalization import ObservationNormalizer, observation_statistics


def test_neighbourhood_mean_averages_each_agent_with_its_neighbours():
    stream = torch.Generator().manual_seed(0)
    values = torch.randn(4, 5, 3, generator=stream)
    neighbours = nearest_neighbours(torch.randn(4, 5, 6, generator=stream), k=2)
    mean = neighbourhood_mean(values, neighbours)
    for b in range(4):
        for i in range(5):
            members = [i, *neighbours[b, i].tolist()]
            assert torch.allclose(mean[b, i], values[b, members].mean(0), atol=1e-6)


def test_inputs_hold_the_own_observation_beside_the_neighbourhood_mean():
    stream = torch.Generator().manual_seed(1)
    observations = torch.randn(2, 3, 4, generator=stream)
    neighbours = nearest_neighbours(observations, k=1)
    with_own = AgentCritics(3, 4, 2, own_observation=True).inputs(observations, neighbours)
    mean_only = AgentCritics(3, 4, 2, own_observation=False).inputs(observations, neighbours)
    assert with_own.shape == (2, 3, 8) and mean_only.shape == (2, 3, 4)
    assert torch.equal(with_own[..., :4], observations)
    assert torch.allclose(with_own[..., 4:], mean_only)
    assert torch.allclose(mean_only, neighbourhood_mean(observations, neighbours))


def test_every_agent_has_its_own_twin_networks():
    torch.manual_seed(0)
    critics = AgentCritics(num_agents=3, obs_dim=4, act_dim=2, hidden_dim=16)
    inputs = torch.randn(5, 3, 8)
    actions = torch.zeros(5, 3, 2)
    q = critics(inputs, actions)
    assert q.shape == (2, 5, 3)
    assert (q[0] - q[1]).abs().min() > 0  # two distinct heads
    same_inputs = inputs[:, :1].expand(-1, 3, -1)
    q_same = critics(same_inputs, actions)
    assert (q_same[:, :, 0:1] - q_same[:, :, 1:]).abs().min() > 0  # distinct agents
    actions[:, 1] = 0.7
    changed = critics(inputs, actions)
    assert torch.equal(changed[:, :, [0, 2]], q[:, :, [0, 2]])
    assert (changed[:, :, 1] - q[:, :, 1]).abs().min() > 0


def test_extra_leading_dimensions_give_the_same_values_as_separate_calls():
    torch.manual_seed(0)
    critics = AgentCritics(num_agents=3, obs_dim=4, act_dim=2, hidden_dim=16)
    inputs = torch.randn(5, 3, 8)
    candidates = torch.rand(5, 7, 3, 2)
    together = critics(inputs.unsqueeze(1).expand(-1, 7, -1, -1), candidates)
    assert together.shape == (2, 5, 7, 3)
    for c in range(7):
        assert torch.allclose(together[:, :, c], critics(inputs, candidates[:, c]), atol=1e-6)
    assert torch.equal(
        critics.min_q(inputs, candidates[:, 0]), critics(inputs, candidates[:, 0]).min(0).values
    )


def test_td_target_bootstraps_truncated_steps_but_not_terminated_ones():
    rewards = torch.tensor([[1.0, 2.0], [3.0, 4.0]])
    next_q = torch.tensor([[10.0, 20.0], [30.0, 40.0]])
    terminated = torch.tensor([0.0, 1.0])  # row 0 truncated or running, row 1 terminated
    target = td_target(rewards, terminated, next_q, gamma=0.9)
    assert torch.allclose(target, torch.tensor([[10.0, 20.0], [3.0, 4.0]]))


def test_observation_statistics_pool_transitions_and_agents_in_chunks():
    observations = np.random.default_rng(0).normal(3.0, 2.0, size=(1000, 3, 5))
    mean, std = observation_statistics(observations, chunk_rows=64)
    flat = observations.reshape(-1, 5)
    assert np.allclose(mean.numpy(), flat.mean(0), atol=1e-5)
    assert np.allclose(std.numpy(), flat.std(0), atol=1e-5)
    scaled = ObservationNormalizer(mean, std)(torch.as_tensor(flat, dtype=torch.float32))
    assert torch.allclose(scaled.mean(0), torch.zeros(5), atol=1e-4)
    assert torch.allclose(scaled.std(0, unbiased=False), torch.ones(5), atol=1e-4)
