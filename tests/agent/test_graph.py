import itertools

import numpy as np
import pytest
import torch

from mcgd_agent.diffusion.graph import (
    build_coordination_graph,
    degree_matrix,
    generator_matrix,
    nearest_neighbours,
    select_agents,
    similarity_matrix,
    slots_to_adjacency,
    symmetrise,
)


def brute_force_neighbours(observations: np.ndarray, k: int) -> np.ndarray:
    """The k nearest other agents of each agent, sorted by (distance, index), by plain loops."""
    batch_size, num_agents, _ = observations.shape
    result = np.zeros((batch_size, num_agents, k), dtype=np.int64)
    for b, i in itertools.product(range(batch_size), range(num_agents)):
        others = [j for j in range(num_agents) if j != i]
        distance = {j: np.linalg.norm(observations[b, i] - observations[b, j]) for j in others}
        result[b, i] = sorted(others, key=lambda j: (distance[j], j))[:k]
    return result


@pytest.mark.parametrize(("num_agents", "k"), [(2, 1), (3, 2), (5, 2), (8, 3), (8, 7)])
def test_neighbours_are_the_k_nearest_by_brute_force(num_agents, k):
    stream = torch.Generator().manual_seed(num_agents * 10 + k)
    observations = torch.randn(6, num_agents, 4, generator=stream, dtype=torch.float64)
    neighbours = nearest_neighbours(observations, k)
    assert neighbours.shape == (6, num_agents, k)
    np.testing.assert_array_equal(
        neighbours.numpy(), brute_force_neighbours(observations.numpy(), k)
    )


def test_ties_are_broken_by_the_lower_index():
    # Integer points on a line: many equal distances.
    stream = torch.Generator().manual_seed(3)
    observations = torch.randint(0, 3, (20, 6, 2), generator=stream).float()
    neighbours = nearest_neighbours(observations, 3)
    np.testing.assert_array_equal(
        neighbours.numpy(), brute_force_neighbours(observations.double().numpy(), 3)
    )
    same = torch.zeros(1, 4, 2)
    assert nearest_neighbours(same, 2)[0].tolist() == [[1, 2], [0, 2], [0, 1], [0, 1]]


def test_every_agent_gets_k_distinct_neighbours_other_than_itself():
    stream = torch.Generator().manual_seed(0)
    neighbours = nearest_neighbours(torch.randn(16, 7, 3, generator=stream), 4)
    sorted_slots = neighbours.sort(-1).values
    assert bool((sorted_slots.diff(dim=-1) > 0).all())
    assert not bool((neighbours == torch.arange(7).reshape(1, 7, 1)).any())


def test_k_is_clipped_to_n_minus_one_and_bad_sizes_are_refused():
    assert nearest_neighbours(torch.randn(2, 4, 3), 10).shape == (2, 4, 3)
    with pytest.raises(ValueError, match="at least 2 agents"):
        nearest_neighbours(torch.randn(2, 1, 3), 1)
    with pytest.raises(ValueError, match="positive int"):
        nearest_neighbours(torch.randn(2, 4, 3), 0)
    with pytest.raises(ValueError, match="add a batch dimension"):
        nearest_neighbours(torch.randn(4, 3), 1)
    with pytest.raises(ValueError, match="NaN or infinite"):
        nearest_neighbours(torch.tensor([[[0.0], [float("nan")]]]), 1)


def test_adjacency_marks_exactly_the_neighbour_slots():
    stream = torch.Generator().manual_seed(1)
    graph = build_coordination_graph(torch.randn(5, 6, 3, generator=stream), k=2)
    assert graph.adjacency.sum(-1).eq(2).all()
    picked = graph.adjacency.gather(-1, graph.neighbours)
    assert picked.eq(1).all()
    assert graph.adjacency.diagonal(dim1=-2, dim2=-1).eq(0).all()
    torch.testing.assert_close(graph.symmetric_adjacency, graph.symmetric_adjacency.mT)
    assert bool((graph.symmetric_adjacency >= graph.adjacency).all())


def test_slots_to_adjacency_drops_self_loops_and_merges_repeats():
    slots = torch.tensor([[[0, 1, 1], [2, 2, 1], [0, 0, 0]]])
    adjacency = slots_to_adjacency(slots, 3)
    assert adjacency[0].tolist() == [[0, 1, 0], [0, 0, 1], [1, 0, 0]]
    assert symmetrise(adjacency)[0].tolist() == [[0, 1, 1], [1, 0, 1], [1, 1, 0]]
    with pytest.raises(ValueError, match=r"shape \(B, 4, k\)"):
        slots_to_adjacency(slots, 4)


def test_similarity_is_half_one_plus_cosine_symmetric_with_zero_diagonal():
    stream = torch.Generator().manual_seed(2)
    observations = torch.randn(4, 5, 3, generator=stream, dtype=torch.float64)
    similarity = similarity_matrix(observations, floor=1e-2)
    for b, i, j in itertools.product(range(4), range(5), range(5)):
        if i == j:
            assert similarity[b, i, j].item() == 0.0
            continue
        x, y = observations[b, i].numpy(), observations[b, j].numpy()
        cosine = x @ y / np.linalg.norm(x) / np.linalg.norm(y)
        assert similarity[b, i, j].item() == pytest.approx(max((1 + cosine) / 2, 1e-2))
    torch.testing.assert_close(similarity, similarity.mT, rtol=0, atol=0)
    off_diagonal = similarity[:, ~torch.eye(5, dtype=torch.bool)]
    assert bool((off_diagonal >= 1e-2).all()) and bool((off_diagonal <= 1).all())


def test_opposite_observations_get_the_floor_and_zero_ones_get_one_half():
    observations = torch.tensor([[[1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]]])
    similarity = similarity_matrix(observations, floor=0.05)
    assert similarity[0, 0, 1].item() == pytest.approx(0.05)
    assert similarity[0, 0, 2].item() == pytest.approx(0.5)
    with pytest.raises(ValueError, match=r"floor must lie in \(0, 1\]"):
        similarity_matrix(observations, floor=0.0)


def test_generator_is_similarity_minus_degree_with_rows_summing_to_zero():
    stream = torch.Generator().manual_seed(4)
    similarity = similarity_matrix(torch.randn(3, 6, 4, generator=stream, dtype=torch.float64))
    degree = degree_matrix(similarity)
    torch.testing.assert_close(degree.diagonal(dim1=-2, dim2=-1), similarity.sum(-1))
    generator = generator_matrix(similarity)
    torch.testing.assert_close(generator, similarity - degree)
    torch.testing.assert_close(generator.sum(-1), torch.zeros(3, 6, dtype=torch.float64))
    torch.testing.assert_close(generator, generator.mT)


def test_select_agents_picks_each_graphs_own_entries():
    values = torch.arange(2 * 3 * 2).reshape(2, 3, 2)
    indices = torch.tensor([[[2, 0]], [[1, 1]]])
    selected = select_agents(values, indices)
    assert selected.shape == (2, 1, 2, 2)
    assert selected.tolist() == [[[[4, 5], [0, 1]]], [[[8, 9], [8, 9]]]]
