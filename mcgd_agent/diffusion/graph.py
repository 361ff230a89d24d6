"""The coordination graph of a batch of joint observations (paper section 4.1).

Two structures come from the observations ``(B, n, obs_dim)`` of ``B`` graphs of ``n`` agents:

- the sparse k-NN graph: every agent ``i`` has ``k`` *neighbour slots*, the indices of its ``k``
  nearest other agents by Euclidean observation distance (ties broken by the lower index); its
  adjacency ``E[i, j] = 1`` when a slot of ``i`` points at ``j``;
- the dense similarity ``C = (1 + cos) / 2`` between observations, floored at a small positive value
  and with a zero diagonal, whose generator ``L = C - D`` drives the edge diffusion.

>>> obs = torch.tensor([[[0.0, 1.0], [0.0, 2.0], [5.0, 5.0]]])
>>> build_coordination_graph(obs, k=1).neighbours[0, :, 0].tolist()
[1, 0, 1]
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from mcgd_agent.diffusion.value_checks import refuse_where

DEFAULT_SIMILARITY_FLOOR = 1e-2
"""The least off-diagonal similarity; the spectral gap of ``D - C`` is then ``>= n * floor``."""


@dataclass(frozen=True, eq=False)
class CoordinationGraph:
    """The k-NN coordination graph and the similarity generator of ``B`` joint observations.

    Attributes:
        neighbours: long ``(B, n, k)``, slot ``m`` of agent ``i`` holds its ``m``-th nearest agent.
        adjacency: float ``(B, n, n)``, directed: ``E[i, j] = 1`` when a slot of ``i`` is ``j``.
        symmetric_adjacency: float ``(B, n, n)``, ``max(E, E^T)``, for attention.
        similarity: float ``(B, n, n)``, ``C``: symmetric, zero diagonal, entries in ``[floor, 1]``.
        generator: float ``(B, n, n)``, ``L = C - D``: symmetric, rows summing to zero.
    """

    neighbours: torch.Tensor
    adjacency: torch.Tensor
    symmetric_adjacency: torch.Tensor
    similarity: torch.Tensor
    generator: torch.Tensor


def build_coordination_graph(
    observations: torch.Tensor, k: int, similarity_floor: float = DEFAULT_SIMILARITY_FLOOR
) -> CoordinationGraph:
    """The k-NN graph and the similarity generator of ``observations``.

    Args:
        observations: float ``(B, n, obs_dim)``.
        k: neighbours per agent; clipped to ``n - 1``.
        similarity_floor: the least off-diagonal entry of ``C``, in ``(0, 1]``.
    """
    neighbours = nearest_neighbours(observations, k)
    adjacency = slots_to_adjacency(neighbours, observations.shape[1]).to(observations.dtype)
    similarity = similarity_matrix(observations, similarity_floor)
    return CoordinationGraph(
        neighbours=neighbours,
        adjacency=adjacency,
        symmetric_adjacency=symmetrise(adjacency),
        similarity=similarity,
        generator=generator_matrix(similarity),
    )


def nearest_neighbours(observations: torch.Tensor, k: int) -> torch.Tensor:
    """The ``k`` nearest other agents of each agent by Euclidean observation distance.

    Args:
        observations: float ``(B, n, obs_dim)``.
        k: neighbours per agent, at least 1; a ``k >= n`` is clipped to ``n - 1``.

    Returns:
        long ``(B, n, k)``: nearest first, never the agent itself, ties broken by the lower index.
    """
    _check_observations(observations)
    num_agents = observations.shape[1]
    if not isinstance(k, int) or k < 1:
        raise ValueError(f"k (neighbours per agent) must be a positive int, got {k!r}.")
    k = min(k, num_agents - 1)
    # The direct formula is exact, so equal distances compare equal and the stable sort keeps
    # them in index order.
    distances = torch.cdist(observations, observations, compute_mode="donot_use_mm_for_euclid_dist")
    self_mask = torch.eye(num_agents, dtype=torch.bool, device=observations.device)
    distances = distances.masked_fill(self_mask, float("inf"))
    return torch.argsort(distances, dim=-1, stable=True)[..., :k]


def slots_to_adjacency(slots: torch.Tensor, num_agents: int) -> torch.Tensor:
    """The directed adjacency of neighbour slots; self-loops are dropped.

    Several slots at the same agent give one edge; a slot of ``i`` at ``i`` itself (possible in
    noisy slots) gives none.

    Args:
        slots: long ``(B, n, k)``, values in ``0 .. n - 1``.
        num_agents: ``n``.

    Returns:
        float32 ``(B, n, n)`` of zeros and ones, zero diagonal.
    """
    if slots.ndim != 3 or slots.shape[1] != num_agents:
        raise ValueError(f"slots must have shape (B, {num_agents}, k), got {tuple(slots.shape)}.")
    empty = torch.zeros(*slots.shape[:2], num_agents, device=slots.device)
    self_loops = torch.eye(num_agents, dtype=torch.bool, device=slots.device)
    return empty.scatter(-1, slots, 1.0).masked_fill(self_loops, 0.0)


def select_agents(values: torch.Tensor, indices: torch.Tensor) -> torch.Tensor:
    """The entries of ``values`` at per-graph agent indices: ``values[b, indices[b, ...]]``.

    Args:
        values: ``(B, n, ...)``, one entry per agent (an action, a matrix row).
        indices: long ``(B, ...)``, values in ``0 .. n - 1``, e.g. neighbour slots ``(B, n, k)``.

    Returns:
        ``indices.shape + values.shape[2:]``.
    """
    extra_dims = (1,) * (indices.ndim - 1)
    batch_index = torch.arange(values.shape[0], device=indices.device).reshape(-1, *extra_dims)
    return values[batch_index, indices]


def symmetrise(adjacency: torch.Tensor) -> torch.Tensor:
    """``max(E, E^T)`` of a batch of adjacencies ``(B, n, n)``: an edge either way counts."""
    return torch.maximum(adjacency, adjacency.transpose(-1, -2))


def similarity_matrix(
    observations: torch.Tensor, floor: float = DEFAULT_SIMILARITY_FLOOR
) -> torch.Tensor:
    """``C = (1 + cos(o_i, o_j)) / 2`` floored at ``floor``, with a zero diagonal.

    Cosine similarity lies in ``[-1, 1]``, so ``C`` lies in ``[0, 1]``; the floor keeps every pair
    of agents linked, so ``C - D`` is connected. A zero observation has cosine 0 with all others.

    Args:
        observations: float ``(B, n, obs_dim)``.
        floor: the least off-diagonal entry, in ``(0, 1]``.

    Returns:
        ``(B, n, n)`` in the dtype of ``observations``: symmetric, zero diagonal, off-diagonal
        entries in ``[floor, 1]``.
    """
    _check_observations(observations)
    if not 0 < floor <= 1:
        raise ValueError(f"the similarity floor must lie in (0, 1], got {floor}.")
    norms = observations.norm(dim=-1, keepdim=True)
    unit = observations / norms.clamp_min(torch.finfo(observations.dtype).tiny)
    cosine = (unit @ unit.transpose(-1, -2)).clamp(-1.0, 1.0)
    cosine = (cosine + cosine.transpose(-1, -2)) / 2
    similarity = ((1 + cosine) / 2).clamp_min(floor)
    num_agents = observations.shape[1]
    off_diagonal = 1 - torch.eye(num_agents, dtype=observations.dtype, device=observations.device)
    return similarity * off_diagonal


def degree_matrix(similarity: torch.Tensor) -> torch.Tensor:
    """``D = diag(C.sum(-1))`` of a batch of similarities ``(B, n, n)``."""
    return torch.diag_embed(similarity.sum(-1))


def generator_matrix(similarity: torch.Tensor) -> torch.Tensor:
    """``L = C - D``: the generator of the edge diffusion, symmetric with rows summing to zero."""
    return similarity - degree_matrix(similarity)


def _check_observations(observations: torch.Tensor) -> None:
    if observations.ndim != 3:
        raise ValueError(
            "observations must have shape (B, n, obs_dim), "
            f"got {tuple(observations.shape)}; add a batch dimension for a single graph."
        )
    if observations.shape[1] < 2:
        raise ValueError(
            f"a coordination graph needs at least 2 agents, got n = {observations.shape[1]}."
        )
    if not observations.is_floating_point():
        raise ValueError(f"observations must be floating point, got dtype {observations.dtype}.")
    refuse_where(~torch.isfinite(observations), "observations contain NaN or infinite values.")
