"""Theorem 4.1 numerically: symmetry, additivity, locality and convergence of Q_t = expm(L t)."""

import pytest
import scipy.linalg
import torch

from mcgd_agent.diffusion.heat_kernel import HeatKernel

SIZES = [2, 3, 5, 8]


@pytest.mark.parametrize("num_agents", SIZES)
def test_kernel_equals_the_matrix_exponential(random_generator, num_agents):
    generator = random_generator(4, num_agents, seed=num_agents)
    kernel = HeatKernel(generator)
    times = torch.tensor([0.05, 0.4, 1.3, 3.0], dtype=torch.float64)
    expected = torch.linalg.matrix_exp(generator * times.reshape(-1, 1, 1))
    torch.testing.assert_close(kernel(times), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("num_agents", SIZES)
def test_kernel_is_symmetric(random_generator, num_agents):
    kernel = HeatKernel(random_generator(5, num_agents, seed=1))
    q = kernel(0.7)
    torch.testing.assert_close(q, q.mT, rtol=0, atol=1e-14)


@pytest.mark.parametrize("num_agents", SIZES)
def test_kernel_is_additive(random_generator, num_agents):
    kernel = HeatKernel(random_generator(5, num_agents, seed=2))
    s = torch.tensor([0.1, 0.5, 1.0, 0.02, 2.0], dtype=torch.float64)
    t = torch.tensor([0.3, 0.5, 0.25, 1.5, 0.01], dtype=torch.float64)
    torch.testing.assert_close(kernel(s + t), kernel(s) @ kernel(t), rtol=0, atol=1e-12)


@pytest.mark.parametrize("num_agents", SIZES)
def test_kernel_at_time_zero_is_the_identity(random_generator, num_agents):
    kernel = HeatKernel(random_generator(3, num_agents, seed=3))
    identity = torch.eye(num_agents, dtype=torch.float64).expand(3, -1, -1)
    torch.testing.assert_close(kernel(0.0), identity, rtol=0, atol=1e-12)
    # Locality: Q_t = I + t L + O(t^2).
    t = 1e-6
    first_order = identity + t * random_generator(3, num_agents, seed=3)
    torch.testing.assert_close(kernel(t), first_order, rtol=0, atol=1e-10)


@pytest.mark.parametrize("num_agents", SIZES)
def test_kernel_converges_to_uniform(random_generator, num_agents):
    kernel = HeatKernel(random_generator(6, num_agents, seed=4))
    # exp(-gap t) = e^-30: every mode but the constant one has died out.
    q = kernel(30.0 / kernel.spectral_gap)
    uniform = torch.full_like(q, 1.0 / num_agents)
    torch.testing.assert_close(q, uniform, rtol=0, atol=1e-12)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_kernel_rows_are_distributions(random_generator, dtype):
    kernel = HeatKernel(random_generator(8, 6, seed=5, dtype=dtype))
    for time in [0.0, 1e-4, 0.1, 2.0, 50.0]:
        q = kernel(time)
        assert bool((q >= 0).all())
        torch.testing.assert_close(q.sum(-1), torch.ones(8, 6, dtype=dtype), rtol=0, atol=1e-6)


def test_spectral_gap_is_the_second_eigenvalue_of_d_minus_c(random_generator):
    generator = random_generator(4, 5, seed=6)
    kernel = HeatKernel(generator)
    for b in range(4):
        laplacian_eigenvalues = scipy.linalg.eigvalsh(-generator[b].numpy())
        assert laplacian_eigenvalues[0] == pytest.approx(0.0, abs=1e-12)
        assert kernel.spectral_gap[b].item() == pytest.approx(laplacian_eigenvalues[1], rel=1e-10)
        assert kernel.spectral_gap[b].item() >= 5 * 1e-2  # n * default similarity floor


def test_invalid_generators_are_refused():
    with pytest.raises(ValueError, match="symmetric with rows summing to 0"):
        HeatKernel(torch.tensor([[[-1.0, 1.0], [0.5, -0.5]]]))
    with pytest.raises(ValueError, match="off-diagonal entries must be >= 0"):
        HeatKernel(torch.tensor([[[1.0, -1.0], [-1.0, 1.0]]]))
    with pytest.raises(ValueError, match=r"shape \(B, n, n\)"):
        HeatKernel(torch.zeros(3, 3))
    kernel = HeatKernel(torch.tensor([[[-1.0, 1.0], [1.0, -1.0]]]))
    with pytest.raises(ValueError, match="must be >= 0"):
        kernel(-0.1)
    with pytest.raises(ValueError, match="one per graph"):
        kernel(torch.tensor([0.1, 0.2]))


def test_a_table_of_times_gives_one_kernel_per_time_and_graph(random_generator):
    kernel = HeatKernel(random_generator(3, 4, seed=3))
    table = torch.tensor([[0.1, 0.2, 0.3], [1.0, 0.0, 2.5]], dtype=torch.float64)
    stacked = kernel(table)
    assert stacked.shape == (2, 3, 4, 4)
    for row in range(2):
        torch.testing.assert_close(stacked[row], kernel(table[row]), rtol=0, atol=1e-14)
