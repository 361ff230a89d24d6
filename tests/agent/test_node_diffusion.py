import itertools
import math

import numpy as np
import pytest
import torch

from mcgd_agent.diffusion.graph import nearest_neighbours
from mcgd_agent.diffusion.node_diffusion import NodeDiffusion, decode_one_hot, one_hot_actions
from mcgd_agent.diffusion.schedule import NoiseSchedule

SCHEDULE = NoiseSchedule.linear(50)


def random_actions(batch_size, num_agents, action_dim, seed, dtype=torch.float64):
    stream = torch.Generator().manual_seed(seed)
    actions = torch.randn(batch_size, num_agents, action_dim, generator=stream, dtype=dtype)
    observations = torch.randn(batch_size, num_agents, 4, generator=stream, dtype=dtype)
    return actions, nearest_neighbours(observations, 2)


def empirical_covariance(samples: torch.Tensor) -> torch.Tensor:
    """Per-agent covariance over the draws of ``samples`` (draws, n, d): ``(n, d, d)``."""
    centred = samples - samples.mean(0)
    return torch.einsum("bni,bnj->nij", centred, centred) / (samples.shape[0] - 1)


def test_covariance_has_trace_d_and_eigenvalues_at_least_rho():
    actions, neighbours = random_actions(8, 5, 3, seed=0)
    for shrinkage in [0.1, 0.5, 1.0]:
        covariance = NodeDiffusion(SCHEDULE, shrinkage).covariance(actions, neighbours)
        assert covariance.shape == (8, 5, 3, 3)
        torch.testing.assert_close(covariance, covariance.mT)
        trace = covariance.diagonal(dim1=-2, dim2=-1).sum(-1)
        torch.testing.assert_close(trace, torch.full((8, 5), 3.0, dtype=torch.float64))
        assert torch.linalg.eigvalsh(covariance).min().item() >= shrinkage - 1e-12


def test_covariance_shrinks_the_neighbourhood_spread_by_brute_force():
    actions, neighbours = random_actions(3, 4, 2, seed=1)
    covariance = NodeDiffusion(SCHEDULE, shrinkage=0.3).covariance(actions, neighbours)
    for b, i in itertools.product(range(3), range(4)):
        members = [i, *neighbours[b, i].tolist()]  # the agent and its k neighbours
        spread = np.cov(actions[b, members].numpy(), rowvar=False, bias=True)
        expected = 0.7 * 2 * spread / np.trace(spread) + 0.3 * np.eye(2)
        np.testing.assert_allclose(covariance[b, i].numpy(), expected, rtol=0, atol=1e-12)


def test_neighbourhood_without_spread_gets_the_identity():
    actions = torch.tensor([[[0.3, -0.2], [0.3, -0.2], [0.3, -0.2]]])
    neighbours = torch.tensor([[[1, 2], [0, 2], [0, 1]]])
    covariance = NodeDiffusion(SCHEDULE).covariance(actions, neighbours)
    torch.testing.assert_close(covariance, torch.eye(2).expand(1, 3, 2, 2))


def test_isotropic_flag_gives_the_identity():
    actions, neighbours = random_actions(4, 5, 3, seed=2)
    nodes = NodeDiffusion(SCHEDULE, isotropic=True)
    identity = torch.eye(3, dtype=torch.float64).expand(4, 5, 3, 3)
    torch.testing.assert_close(nodes.covariance(actions, neighbours), identity)
    torch.testing.assert_close(nodes.noise_factor(actions, neighbours), identity)


def test_noise_factor_is_the_cholesky_factor():
    actions, neighbours = random_actions(4, 5, 3, seed=3, dtype=torch.float32)
    nodes = NodeDiffusion(SCHEDULE)
    factor = nodes.noise_factor(actions, neighbours)
    torch.testing.assert_close(factor, factor.tril())
    torch.testing.assert_close(factor @ factor.mT, nodes.covariance(actions, neighbours))


@pytest.mark.parametrize("step", [5, 30, 50])
def test_forward_marginal_matches_monte_carlo(step):
    # Tolerances: with 200k draws and variances <= 3, the standard error of a mean is <= 0.004
    # and of a covariance entry <= 0.01; the bounds are about five of those.
    draws = 200_000
    actions, neighbours = random_actions(1, 3, 3, seed=4)
    nodes = NodeDiffusion(SCHEDULE)
    covariance = nodes.covariance(actions, neighbours)
    factor = torch.linalg.cholesky(covariance).expand(draws, -1, -1, -1)
    noisy = nodes.q_sample(
        actions.expand(draws, -1, -1), step, factor, torch.Generator().manual_seed(step)
    )
    alpha_bar = math.prod(1 - beta for beta in SCHEDULE.betas[:step].tolist())
    torch.testing.assert_close(noisy.mean(0), math.sqrt(alpha_bar) * actions[0], rtol=0, atol=0.02)
    empirical = empirical_covariance(noisy)
    torch.testing.assert_close(empirical, (1 - alpha_bar) * covariance[0], rtol=0, atol=0.05)


def gaussian_posterior(clean, noisy, covariance, alpha_bar_s, alpha_bar_k):
    """q(a_s | a_k, a_0) by conditioning the joint Gaussian of (a_s, a_k) given a_0."""
    alpha = alpha_bar_k / alpha_bar_s
    cov_ss = (1 - alpha_bar_s) * covariance
    cov_sk = math.sqrt(alpha) * cov_ss
    cov_kk = alpha * cov_ss + (1 - alpha) * covariance
    gain = torch.linalg.solve(cov_kk, cov_sk.mT).mT  # cov_sk cov_kk^-1
    residual = (noisy - math.sqrt(alpha_bar_k) * clean).unsqueeze(-1)
    mean = math.sqrt(alpha_bar_s) * clean + (gain @ residual).squeeze(-1)
    return mean, cov_ss - gain @ cov_sk.mT


@pytest.mark.parametrize(("later", "earlier"), [(1, 0), (2, 1), (25, 24), (50, 49), (40, 7)])
def test_ddpm_posterior_matches_gaussian_conditioning(later, earlier):
    actions, neighbours = random_actions(2, 4, 3, seed=5)
    stream = torch.Generator().manual_seed(later)
    noisy = torch.randn(2, 4, 3, generator=stream, dtype=torch.float64)
    nodes = NodeDiffusion(SCHEDULE)
    covariance = nodes.covariance(actions, neighbours)
    earlier_steps = None if earlier == later - 1 else earlier
    mean, variance = nodes.posterior_mean_variance(noisy, actions, later, earlier_steps)
    betas = SCHEDULE.betas.tolist()
    alpha_bar_s = math.prod(1 - beta for beta in betas[:earlier])
    alpha_bar_k = math.prod(1 - beta for beta in betas[:later])
    expected_mean, expected_covariance = gaussian_posterior(
        actions, noisy, covariance, alpha_bar_s, alpha_bar_k
    )
    torch.testing.assert_close(mean, expected_mean, rtol=0, atol=1e-12)
    # variance is (B, 1, 1), shaped for actions; one more axis spans Sigma_i's (B, n, d, d).
    torch.testing.assert_close(
        variance.unsqueeze(-1) * covariance, expected_covariance, rtol=0, atol=1e-12
    )


def test_ddpm_step_draws_posterior_noise_shaped_by_sigma():
    draws = 100_000
    actions, neighbours = random_actions(1, 2, 2, seed=6)
    nodes = NodeDiffusion(SCHEDULE)
    covariance = nodes.covariance(actions, neighbours)
    noisy = torch.randn(1, 2, 2, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    mean, variance = nodes.posterior_mean_variance(noisy, actions, 30, 20)
    samples = nodes.ddpm_step(
        noisy.expand(draws, -1, -1),
        actions.expand(draws, -1, -1),
        30,
        torch.linalg.cholesky(covariance).expand(draws, -1, -1, -1),
        earlier_steps=20,
        generator=torch.Generator().manual_seed(1),
    )
    torch.testing.assert_close(samples.mean(0), mean[0], rtol=0, atol=0.02)
    empirical = empirical_covariance(samples)
    torch.testing.assert_close(empirical, variance[0] * covariance[0], rtol=0, atol=0.03)


def test_reverse_steps_to_zero_return_the_prediction():
    actions, neighbours = random_actions(3, 4, 2, seed=7)
    nodes = NodeDiffusion(SCHEDULE)
    factor = nodes.noise_factor(actions, neighbours)
    noisy = torch.randn(3, 4, 2, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    steps = torch.tensor([1, 10, 50])
    torch.testing.assert_close(nodes.ddpm_step(noisy, actions, steps, factor, 0), actions)
    torch.testing.assert_close(nodes.ddim_step(noisy, actions, steps, 0), actions)


def test_ddim_step_with_the_true_clean_actions_keeps_the_noise():
    actions, neighbours = random_actions(2, 4, 3, seed=8)
    nodes = NodeDiffusion(SCHEDULE)
    factor = nodes.noise_factor(actions, neighbours)
    noise = torch.randn(2, 4, 3, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    noisy = nodes.add_noise(actions, noise, 40, factor)
    for earlier in [39, 20, 1]:
        torch.testing.assert_close(
            nodes.ddim_step(noisy, actions, 40, earlier),
            nodes.add_noise(actions, noise, earlier, factor),
        )


def test_sampling_is_deterministic_for_a_seed():
    actions, neighbours = random_actions(2, 4, 3, seed=9, dtype=torch.float32)
    nodes = NodeDiffusion(SCHEDULE)
    factor = nodes.noise_factor(actions, neighbours)

    def draw(seed: int) -> tuple[torch.Tensor, torch.Tensor]:
        stream = torch.Generator().manual_seed(seed)
        noisy = nodes.q_sample(actions, 25, factor, stream)
        return noisy, nodes.ddpm_step(noisy, actions, 25, factor, generator=stream)

    assert all(torch.equal(a, b) for a, b in zip(draw(5), draw(5), strict=True))
    assert not torch.equal(draw(5)[0], draw(6)[0])
    assert draw(5)[0].dtype == torch.float32


def test_one_hot_actions_survive_light_noise_and_vanish_at_the_last_step():
    draws, num_actions = 40_000, 4
    stream = torch.Generator().manual_seed(4)
    indices = torch.randint(num_actions, (draws, 3), generator=stream)
    nodes_clean = one_hot_actions(indices, num_actions)
    assert torch.equal(decode_one_hot(nodes_clean), indices)
    neighbours = torch.tensor([[1, 2], [0, 2], [0, 1]]).expand(draws, -1, -1)
    anisotropic = NodeDiffusion(SCHEDULE)
    factor = anisotropic.noise_factor(nodes_clean, neighbours)
    lightly_noised = anisotropic.q_sample(nodes_clean, 3, factor, stream)
    assert decode_one_hot(lightly_noised).eq(indices).double().mean().item() > 0.99
    isotropic = NodeDiffusion(SCHEDULE, isotropic=True)
    identity = isotropic.noise_factor(nodes_clean, neighbours)
    fully_noised = isotropic.q_sample(nodes_clean, 50, identity, stream)
    frequencies = torch.nn.functional.one_hot(decode_one_hot(fully_noised), 4).double().mean(0)
    torch.testing.assert_close(frequencies, torch.full_like(frequencies, 0.25), rtol=0, atol=0.015)


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="shrinkage must lie in"):
        NodeDiffusion(SCHEDULE, shrinkage=0.0)
    nodes = NodeDiffusion(SCHEDULE)
    actions, neighbours = random_actions(2, 4, 3, seed=10)
    with pytest.raises(ValueError, match=r"neighbours must have shape \(2, 4, k\)"):
        nodes.covariance(actions, neighbours[:1])
    with pytest.raises(ValueError, match=r"noise_factor must have shape \(B, n, d, d\)"):
        nodes.add_noise(actions, actions, 3, torch.eye(3).expand(2, 4, 3, 3)[:, :2])
    with pytest.raises(ValueError, match=r"shape \(B, n, d\)"):
        nodes.ddim_step(actions[0], actions[0], 3)
    with pytest.raises(ValueError, match="earlier step s < k"):
        nodes.posterior_mean_variance(actions, actions, 3, 3)
    with pytest.raises(ValueError, match=r"discrete actions must lie in 0\.\.3"):
        one_hot_actions(torch.tensor([[4]]), 4)
    with pytest.raises(ValueError, match="long indices"):
        one_hot_actions(torch.tensor([[1.0]]), 4)


@pytest.mark.parametrize("isotropic", [True, False])
def test_the_clean_actions_follow_back_from_the_noise_that_was_added(isotropic):
    nodes = NodeDiffusion(NoiseSchedule.from_name("vp", 5), isotropic=isotropic)
    actions, neighbours = random_actions(6, 3, 2, seed=4)
    actions = actions.clamp(-0.99, 0.99)
    factor = nodes.noise_factor(actions, neighbours)
    noise = torch.randn(
        actions.shape, generator=torch.Generator().manual_seed(1), dtype=actions.dtype
    )
    steps = torch.tensor([1, 2, 3, 4, 5, 5])
    noisy = nodes.add_noise(actions, noise, steps, factor)
    torch.testing.assert_close(nodes.clean_from_noise(noisy, noise, steps, factor), actions)
    far = nodes.clean_from_noise(noisy, noise - 50.0, steps, factor)
    assert float(far.abs().max()) == 1.0  # clipped to the action box
