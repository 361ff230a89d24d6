"""The noise processes of one MCGD agent, bundled: schedule, k-NN graph, edge and node diffusion.

Training (:mod:`mcgd_agent.mcgd.learner`) and sampling (:mod:`mcgd_agent.mcgd.sampler`) both
read the graph of the observations and the noise processes through :class:`GraphDiffusion`, so
the two agree on ``K``, ``k`` and the ablations.

>>> import torch
>>> processes = GraphDiffusion.from_config(MCGDConfig(diffusion_steps=60))
>>> graph = processes.coordination_graph(torch.randn(4, 3, 6))
>>> tuple(graph.neighbours.shape), processes.schedule.num_steps
((4, 3, 1), 60)
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from mcgd_agent.diffusion.edge_diffusion import EdgeDiffusion
from mcgd_agent.diffusion.graph import (
    CoordinationGraph,
    build_coordination_graph,
    slots_to_adjacency,
    symmetrise,
)
from mcgd_agent.diffusion.node_diffusion import NodeDiffusion
from mcgd_agent.diffusion.schedule import NoiseSchedule
from mcgd_agent.mcgd.config import MCGDConfig


@dataclass(frozen=True, eq=False)
class GraphDiffusion:
    """The parameter-free half of MCGD.

    Attributes:
        schedule: the betas shared by both processes.
        nodes: the (anisotropic or isotropic) action diffusion.
        num_neighbours: ``k`` of the k-NN graph.
        edge_diffusion: whether edges are diffused (off: the graph stays the k-NN graph).
    """

    schedule: NoiseSchedule
    nodes: NodeDiffusion
    num_neighbours: int
    edge_diffusion: bool

    @classmethod
    def from_config(cls, config: MCGDConfig) -> GraphDiffusion:
        """The processes a config describes."""
        schedule = NoiseSchedule.from_name(config.noise_schedule, config.diffusion_steps)
        nodes = NodeDiffusion(schedule, shrinkage=config.shrinkage, isotropic=config.isotropic)
        return cls(schedule, nodes, config.num_neighbours, config.edge_diffusion)

    def coordination_graph(self, observations: torch.Tensor) -> CoordinationGraph:
        """The clean k-NN graph and similarity generator of ``observations (B, n, obs_dim)``."""
        return build_coordination_graph(observations, self.num_neighbours)

    def edges(self, graph: CoordinationGraph, copies: int = 1) -> EdgeDiffusion:
        """The edge process of ``graph``, each graph repeated ``copies`` times (one per chain).

        Returns:
            an :class:`EdgeDiffusion` over ``B * copies`` graphs, copies of a graph adjacent.
        """
        generator = graph.generator
        if copies > 1:
            generator = generator.repeat_interleave(copies, dim=0)
        return EdgeDiffusion(self.schedule, generator)


def slot_adjacency(slots: torch.Tensor) -> torch.Tensor:
    """The symmetric adjacency the denoiser attends over, from neighbour slots ``(B, n, k)``.

    Returns:
        float ``(B, n, n)``, zero diagonal: ``E[i, j] = 1`` when a slot of ``i`` is ``j`` or a
        slot of ``j`` is ``i``.
    """
    return symmetrise(slots_to_adjacency(slots, slots.shape[1]))
