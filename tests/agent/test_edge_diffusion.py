import itertools
import math

import pytest
import torch

from mcgd_agent.diffusion.edge_diffusion import (
    EdgeDiffusion,
    edge_cross_entropy,
    sample_categorical,
)
from mcgd_agent.diffusion.graph import build_coordination_graph, generator_matrix
from mcgd_agent.diffusion.schedule import NoiseSchedule

SCHEDULES = {"linear": NoiseSchedule.linear(50), "cosine": NoiseSchedule.cosine(50)}


def frequency_tolerance(probabilities: torch.Tensor, draws: int) -> torch.Tensor:
    """Five standard errors of an empirical frequency, plus a little slack."""
    return 5 * (probabilities * (1 - probabilities) / draws).sqrt() + 2e-3


@pytest.mark.parametrize("schedule_name", sorted(SCHEDULES))
@pytest.mark.parametrize("num_agents", [2, 3, 6, 12])
def test_last_step_is_uniform_within_tolerance_for_every_graph(
    random_generator, schedule_name, num_agents
):
    generator = random_generator(16, num_agents, seed=num_agents, dtype=torch.float32)
    edges = EdgeDiffusion(SCHEDULES[schedule_name], generator, uniform_tolerance=1e-3)
    deviation = (edges.cumulative(50) - 1 / num_agents).abs().amax(dim=(-1, -2))
    assert bool((deviation <= 1e-3).all())
    # The scaling is not wasteful: some entry is still >= tol / (n - 1) away from uniform.
    assert bool((deviation >= 1e-3 / (num_agents - 1) * 0.98).all())


def test_step_zero_is_the_identity(random_generator):
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(3, 5, seed=0))
    torch.testing.assert_close(
        edges.cumulative(0), torch.eye(5, dtype=torch.float64).expand(3, -1, -1)
    )


def test_one_step_transition_is_the_exponential_of_its_beta(random_generator):
    generator = random_generator(4, 5, seed=1)
    schedule = SCHEDULES["cosine"]
    edges = EdgeDiffusion(schedule, generator)
    for k in [1, 17, 50]:
        time = edges.time_scale * schedule.betas[k - 1]
        expected = torch.linalg.matrix_exp(generator * time.reshape(-1, 1, 1))
        torch.testing.assert_close(edges.transition(k - 1, k), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("start", "end"), [(0, 50), (3, 4), (10, 37), (20, 20)])
def test_transition_between_any_steps_is_the_product_of_the_one_step_ones(
    random_generator, start, end
):
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(4, 4, seed=2))
    product = torch.eye(4, dtype=torch.float64).expand(4, -1, -1)
    for k in range(start + 1, end + 1):
        product = product @ edges.transition(k - 1, k)
    torch.testing.assert_close(edges.transition(start, end), product, rtol=0, atol=1e-12)
    torch.testing.assert_close(
        edges.cumulative(start) @ edges.transition(start, end), edges.cumulative(end)
    )


def test_transition_per_graph_steps_and_backwards_refusal(random_generator):
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(2, 4, seed=3))
    per_graph = edges.transition(torch.tensor([1, 5]), torch.tensor([9, 5]))
    torch.testing.assert_close(per_graph[0], edges.transition(1, 9)[0])
    torch.testing.assert_close(per_graph[1], torch.eye(4, dtype=torch.float64))
    with pytest.raises(ValueError, match="Use posterior"):
        edges.transition(9, 1)


def test_forward_samples_follow_the_rows_of_qbar(random_generator):
    num_agents, draws = 4, 20000
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(2, num_agents, seed=4))
    # Agent i's slots all start at agent (i + 1) mod n.
    start = (torch.arange(num_agents) + 1) % num_agents
    clean_slots = start.reshape(1, -1, 1).expand(2, -1, draws).contiguous()
    steps = torch.tensor([12, 30])
    noisy = edges.q_sample(clean_slots, steps, torch.Generator().manual_seed(0))
    frequencies = torch.nn.functional.one_hot(noisy, num_agents).double().mean(2)
    expected = edges.cumulative(steps)[:, start]
    assert bool(((frequencies - expected).abs() <= frequency_tolerance(expected, draws)).all())


def brute_force_posterior(edges, generator, clean_probabilities, noisy_slots, later, earlier):
    """p(x_s | x_k) = sum_x0 p_hat(x0) q(x_s | x0) q(x_k | x_s), normalised, by enumeration.

    q(x_s | x0) is the matrix exponential at tau_s; q(x_k | x_s) the product of the one-step
    matrix exponentials s+1 .. k.
    """
    betas = edges.schedule.betas
    batch_size, num_agents, num_slots = noisy_slots.shape
    result = torch.zeros(batch_size, num_agents, num_slots, num_agents, dtype=torch.float64)
    for b in range(batch_size):
        scale = edges.time_scale[b]
        marginal = torch.linalg.matrix_exp(generator[b] * scale * betas[:earlier].sum())
        chain = torch.eye(num_agents, dtype=torch.float64)
        for j in range(earlier, later):
            chain = chain @ torch.linalg.matrix_exp(generator[b] * scale * betas[j])
        for i, m in itertools.product(range(num_agents), range(num_slots)):
            x_k = noisy_slots[b, i, m]
            weights = torch.zeros(num_agents, dtype=torch.float64)
            for x_s, x_0 in itertools.product(range(num_agents), range(num_agents)):
                weights[x_s] += (
                    clean_probabilities[b, i, x_0] * marginal[x_0, x_s] * chain[x_s, x_k]
                )
            result[b, i, m] = weights / weights.sum()
    return result


@pytest.mark.parametrize("num_agents", [3, 4])
@pytest.mark.parametrize(("later", "earlier"), [(1, 0), (7, 6), (50, 49), (30, 12), (50, 0)])
def test_posterior_is_bayes_rule_by_enumeration(random_generator, num_agents, later, earlier):
    generator = random_generator(2, num_agents, seed=later + num_agents)
    edges = EdgeDiffusion(SCHEDULES["linear"], generator)
    stream = torch.Generator().manual_seed(5)
    clean_probabilities = torch.softmax(
        torch.randn(2, num_agents, num_agents, generator=stream, dtype=torch.float64), -1
    )
    noisy_slots = torch.randint(num_agents, (2, num_agents, 2), generator=stream)
    earlier_steps = None if earlier == later - 1 else earlier
    posterior = edges.posterior(noisy_slots, clean_probabilities, later, earlier_steps)
    expected = brute_force_posterior(
        edges, generator, clean_probabilities, noisy_slots, later, earlier
    )
    torch.testing.assert_close(posterior, expected, rtol=0, atol=1e-10)


def test_posterior_to_step_zero_under_a_certain_prediction_is_that_agent(random_generator):
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(3, 5, seed=6))
    target = torch.tensor([3, 0, 1, 4, 2])
    certain = torch.nn.functional.one_hot(target, 5).double().expand(3, -1, -1)
    noisy_slots = torch.randint(5, (3, 5, 2), generator=torch.Generator().manual_seed(1))
    posterior = edges.posterior(noisy_slots, certain, torch.tensor([1, 20, 50]), 0)
    expected = certain.unsqueeze(2).expand(-1, -1, 2, -1)
    torch.testing.assert_close(posterior, expected, rtol=0, atol=1e-12)


def test_posterior_samples_follow_the_posterior(random_generator):
    num_agents, draws = 4, 20000
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(1, num_agents, seed=7))
    clean_probabilities = torch.softmax(
        torch.randn(1, num_agents, num_agents, generator=torch.Generator().manual_seed(2)), -1
    ).double()
    noisy_slots = torch.full((1, num_agents, draws), 2)
    probabilities = edges.posterior(noisy_slots, clean_probabilities, 25, 10)[:, :, 0]
    samples = edges.sample_posterior(
        noisy_slots, clean_probabilities, 25, 10, generator=torch.Generator().manual_seed(3)
    )
    frequencies = torch.nn.functional.one_hot(samples, num_agents).double().mean(2)
    tolerance = frequency_tolerance(probabilities, draws)
    assert bool(((frequencies - probabilities).abs() <= tolerance).all())


def test_prior_samples_are_uniform_over_agents(random_generator):
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(2, 5, seed=8))
    draws = 20000
    prior = edges.sample_prior(draws, torch.Generator().manual_seed(4))
    assert prior.shape == (2, 5, draws)
    frequencies = torch.nn.functional.one_hot(prior, 5).double().mean(2)
    uniform = torch.full_like(frequencies, 0.2)
    assert bool(((frequencies - uniform).abs() <= frequency_tolerance(uniform, draws)).all())


def test_sampling_is_deterministic_for_a_seed(random_generator):
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(4, 6, seed=9))
    clean = torch.randint(6, (4, 6, 3), generator=torch.Generator().manual_seed(0))
    prediction = torch.full((4, 6, 6), 1 / 6, dtype=torch.float64)

    def draw(seed: int) -> list[torch.Tensor]:
        stream = torch.Generator().manual_seed(seed)
        return [
            edges.q_sample(clean, 20, stream),
            edges.sample_prior(3, stream),
            edges.sample_posterior(clean, prediction, 20, generator=stream),
        ]

    for first, second in zip(draw(11), draw(11), strict=True):
        assert torch.equal(first, second)
    assert not all(torch.equal(a, b) for a, b in zip(draw(11), draw(12), strict=True))


def test_sample_categorical_never_draws_an_impossible_category():
    probabilities = torch.tensor([[0.0, 0.5, 0.0, 0.5], [0.0, 0.0, 0.0, 1.0]]).repeat(5000, 1)
    samples = sample_categorical(probabilities, torch.Generator().manual_seed(0))
    assert set(samples[0::2].tolist()) == {1, 3}
    assert set(samples[1::2].tolist()) == {3}
    assert abs(samples[0::2].eq(1).double().mean().item() - 0.5) < 0.03


def test_edge_cross_entropy_matches_the_hand_computation():
    stream = torch.Generator().manual_seed(5)
    graph = build_coordination_graph(torch.randn(3, 5, 4, generator=stream), k=2)
    logits = torch.randn(3, 5, 5, generator=stream)
    log_p = torch.log_softmax(logits, -1)
    expected = -sum(
        log_p[b, i, graph.neighbours[b, i]].sum() for b in range(3) for i in range(5)
    ) / (3 * 5)
    assert edge_cross_entropy(logits, graph.adjacency).item() == pytest.approx(expected.item())
    # The best prediction spreads each row evenly over the k neighbours: loss k log k.
    best = torch.where(graph.adjacency > 0, 0.0, float("-inf"))
    assert edge_cross_entropy(best, graph.adjacency).item() == pytest.approx(2 * math.log(2))
    with pytest.raises(ValueError, match=r"shape \(B, n, n\)"):
        edge_cross_entropy(logits[:, :4], graph.adjacency)


def test_bad_inputs_are_refused(random_generator):
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(2, 3, seed=10))
    good_slots = torch.zeros(2, 3, 2, dtype=torch.long)
    uniform = torch.full((2, 3, 3), 1 / 3, dtype=torch.float64)
    with pytest.raises(ValueError, match="row-stochastic"):
        edges.posterior(good_slots, uniform * 2, 5)
    with pytest.raises(ValueError, match=r"slot values must lie in 0\.\.2"):
        edges.posterior(good_slots + 3, uniform, 5)
    with pytest.raises(ValueError, match="must be long"):
        edges.q_sample(good_slots.float(), 5)
    with pytest.raises(ValueError, match=r"shape \(2, 3, 3\)"):
        edges.posterior(good_slots, uniform[:, :2], 5)
    with pytest.raises(ValueError, match="earlier step s < k"):
        edges.posterior(good_slots, uniform, 5, 7)
    with pytest.raises(ValueError, match="uniform_tolerance"):
        EdgeDiffusion(SCHEDULES["linear"], random_generator(2, 3, seed=10), uniform_tolerance=0.9)


def test_a_disconnected_similarity_graph_is_refused():
    similarity = torch.tensor([[[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]]]).double()
    with pytest.raises(ValueError, match="disconnected"):
        EdgeDiffusion(SCHEDULES["linear"], generator_matrix(similarity))


def test_reverse_kernels_equal_the_per_step_transition_and_cumulative(random_generator):
    edges = EdgeDiffusion(SCHEDULES["cosine"], random_generator(3, 5, seed=4))
    steps = SCHEDULES["cosine"].sampling_steps(7)
    kernels = edges.reverse_kernels(steps)
    assert kernels.transitions.shape == (7, 3, 5, 5)
    for index, (later, earlier) in enumerate(zip(steps[:-1], steps[1:])):
        torch.testing.assert_close(
            kernels.transitions[index], edges.transition(earlier, later), rtol=0, atol=1e-12
        )
        torch.testing.assert_close(
            kernels.cumulatives[index], edges.cumulative(earlier), rtol=0, atol=1e-12
        )


@pytest.mark.parametrize("steps", [[50], [10, 20], [50, 50, 0], [60, 10, 0]])
def test_reverse_kernels_refuse_a_chain_that_does_not_decrease_within_0_to_k(
    random_generator, steps
):
    edges = EdgeDiffusion(SCHEDULES["linear"], random_generator(2, 3, seed=5))
    with pytest.raises(ValueError):
        edges.reverse_kernels(steps)
