"""MCGD's policy sampling (paper section 4.3, Algorithm 1): the reverse chain that turns the
observations of ``B`` environments into one joint action each.

For every environment:

1. each agent ``i`` draws ``N`` candidate actions uniformly in its action box (one-hot vectors of
   random actions if discrete) and keeps the one its critics ``min(Q1_i, Q2_i)(o_bar_i, .)``
   rate highest;
2. the chains start: with ``chains="per_agent"`` (Algorithm 1) agent ``i`` runs its own chain
   whose node ``i`` is its candidate and whose other nodes are ``N(0, I)`` draws; with
   ``chains="shared"`` one chain holds every agent's own candidate (what every agent would
   compute from the same random numbers). Edge slots start from the stationary distribution
   (``EdgeDiffusion.sample_prior``, the fully connected graph in expectation);
3. over the steps ``K = k_0 > ... > k_m = 0`` (strided when ``m < K``) the denoiser predicts
   ``(E_hat, A_hat)``; slots are drawn from the edge posterior ``k_j -> k_{j+1}``, and nodes
   become ``A_hat`` (``"replace"``, Algorithm 1) or take a DDPM / DDIM step;
4. agent ``i`` executes row ``i`` of its chain's last prediction.

With ``selection="final"`` the critics choose at the end instead: ``N`` shared chains per
environment start from the ``N`` candidates (unscored), and agent ``i`` executes its row of the
chain whose last prediction its critics rate highest (Diffusion-QL's way of choosing). A start
candidate is chosen by its critics but then denoised by a chain whose first prediction, at step
``K``, learned to ignore its nearly pure-noise input; ``docs/agent.md`` measures what is left of
the choice.

Without edge diffusion (MCGD-CD) the graph stays the k-NN graph of the observations.

A :class:`ChainTrace` passed as ``trace`` receives the graph the executed prediction was made on
(for pictures of the learned coordination graph); the actions do not change.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from mcgd_agent.base.noise import RandomStream, integers, standard_normal, uniform
from mcgd_agent.diffusion.edge_diffusion import posterior_weights, sample_categorical
from mcgd_agent.diffusion.graph import CoordinationGraph
from mcgd_agent.diffusion.node_diffusion import decode_one_hot, one_hot_actions
from mcgd_agent.mcgd.config import SamplerSettings
from mcgd_agent.mcgd.processes import GraphDiffusion, slot_adjacency
from mcgd_agent.networks.critics import AgentCritics
from mcgd_agent.networks.denoiser import GraphDenoiser


@dataclass
class ChainTrace:
    """The graph behind a reverse chain's decision, filled by :func:`sample_actions`.

    Attributes:
        graph: the k-NN coordination graph of the observations (``B`` graphs).
        adjacency: float ``(B * c, n, n)``, ``c`` chains per environment (adjacent): the
            symmetric adjacency the last denoiser call read, the one whose prediction is executed.
        edge_probabilities: float ``(B * c, n, n)``: that call's ``p_hat``, row ``i`` the
            probabilities that a slot of agent ``i`` points at each agent (zero diagonal).
    """

    graph: CoordinationGraph | None = None
    adjacency: torch.Tensor | None = None
    edge_probabilities: torch.Tensor | None = None

    def per_environment(self, chain_values: torch.Tensor) -> torch.Tensor:
        """``(B * c, n, n) -> (B, n, n)``: the mean over an environment's chains (with one
        shared chain, that chain's values).

        Raises:
            ValueError: the trace is still empty.
        """
        if self.graph is None:
            raise ValueError("the trace is empty; pass it to sample_actions(trace=...) first.")
        batch, num_agents = self.graph.neighbours.shape[:2]
        return chain_values.view(batch, -1, num_agents, num_agents).mean(dim=1)


def candidate_actions(
    shape: tuple[int, int, int, int],
    discrete: bool,
    generator: RandomStream,
    device: torch.device | str | None = None,
) -> torch.Tensor:
    """``N`` random actions per agent on ``device`` (default the CPU): ``shape = (B, N, n, d)``;
    uniform in ``[-1, 1]^d``, or one-hot vectors of uniformly drawn actions if ``discrete``."""
    batch, count, agents, action_dim = shape
    if discrete:
        indices = integers(0, action_dim, (batch, count, agents), generator, device)
        return one_hot_actions(indices.flatten(1), action_dim).view(shape)
    return uniform(shape, generator, device) * 2 - 1


def best_candidates(
    critics: AgentCritics, critic_inputs: torch.Tensor, candidates: torch.Tensor
) -> torch.Tensor:
    """Each agent's candidate with the highest ``min(Q1_i, Q2_i)``.

    Args:
        critics: the agents' critics.
        critic_inputs: float ``(B, n, f)`` from :meth:`AgentCritics.inputs`.
        candidates: float ``(B, N, n, d)``.

    Returns:
        float ``(B, n, d)``; with one candidate, that candidate (the critics are not run).
    """
    if candidates.shape[1] == 1:
        return candidates[:, 0]
    inputs = critic_inputs.unsqueeze(1).expand(-1, candidates.shape[1], -1, -1)
    best = critics.min_q(inputs, candidates).argmax(dim=1)  # (B, n)
    index = best[:, None, :, None].expand(-1, 1, -1, candidates.shape[-1])
    return candidates.gather(1, index).squeeze(1)


def initial_nodes(own_actions: torch.Tensor, chains: str, generator: RandomStream) -> torch.Tensor:
    """The nodes ``A_K`` of every chain.

    Args:
        own_actions: float ``(B, n, d)``, each agent's chosen candidate.
        chains: ``"per_agent"``: chain ``i`` of an environment holds ``own_actions[:, i]`` at
            node ``i`` and ``N(0, I)`` draws elsewhere; ``"shared"``: one chain holding
            ``own_actions``.

    Returns:
        float ``(B * c, n, d)`` with ``c = n`` or ``1`` chains per environment, adjacent.
    """
    if chains == "shared":
        return own_actions.clone()
    batch, num_agents, action_dim = own_actions.shape
    shape = (batch, num_agents, num_agents, action_dim)
    nodes = standard_normal(shape, generator, own_actions.device)
    diagonal = torch.arange(num_agents, device=own_actions.device)
    nodes[:, diagonal, diagonal] = own_actions
    return nodes.view(batch * num_agents, num_agents, action_dim)


def executed_actions(predicted: torch.Tensor, batch: int, chains: str) -> torch.Tensor:
    """Row ``i`` of agent ``i``'s chain: ``(B * c, n, d) -> (B, n, d)``."""
    if chains == "shared":
        return predicted
    num_agents = predicted.shape[1]
    per_chain = predicted.view(batch, num_agents, num_agents, -1)
    return per_chain.diagonal(dim1=1, dim2=2).transpose(1, 2)


@torch.no_grad()
def sample_actions(
    denoiser: GraphDenoiser,
    critics: AgentCritics,
    processes: GraphDiffusion,
    observations: torch.Tensor,
    settings: SamplerSettings,
    generator: RandomStream = None,
    discrete: bool = False,
    trace: ChainTrace | None = None,
) -> torch.Tensor:
    """One joint action per environment (see the module docstring).

    Args:
        denoiser: the (EMA) denoiser.
        critics: the agents' critics, scoring the candidates.
        processes: the noise processes the denoiser was trained with.
        observations: float ``(B, n, obs_dim)``, every agent's observation.
        settings: steps, node update, candidates, chains.
        generator: the random stream; the same state gives the same actions.
        discrete: actions are one-hot vectors.
        trace: if given, receives the graph of the last denoiser call (the same actions either
            way).

    Returns:
        float ``(B, n, d)``: in ``[-1, 1]``, or one-hot if ``discrete``.
    """
    batch, num_agents, _ = observations.shape
    action_dim = denoiser.action_head.out_features
    graph = processes.coordination_graph(observations)
    shape = (batch, settings.num_candidates, num_agents, action_dim)
    candidates = candidate_actions(shape, discrete, generator, observations.device)
    critic_inputs = critics.inputs(observations, graph.neighbours)
    if settings.selection == "final":
        nodes = candidates.flatten(0, 1)  # (B * N, n, d), an environment's chains adjacent
    else:
        nodes = initial_nodes(
            best_candidates(critics, critic_inputs, candidates), settings.chains, generator
        )
    copies = nodes.shape[0] // batch
    neighbours = graph.neighbours.repeat_interleave(copies, dim=0)
    encoding = denoiser.encode(observations).repeat_interleave(copies)
    steps = processes.schedule.sampling_steps(settings.sampling_steps)
    edges = EdgeChain(processes, graph, copies, steps, generator)
    step_table = denoiser.embed_steps(torch.tensor(steps[:-1], device=observations.device))
    predict = denoiser.weights(num_agents)
    for index, (step, earlier) in enumerate(zip(steps[:-1], steps[1:])):
        edge_logits, predicted = predict(
            nodes, edges.adjacency, encoding, step_table[index : index + 1]
        )
        if earlier == 0:
            break
        edges.step(edge_logits, index)
        nodes = _update_nodes(
            processes, settings.node_update, nodes, predicted, step, earlier, neighbours, generator
        )
    if trace is not None:
        trace.graph, trace.adjacency = graph, edges.adjacency
        trace.edge_probabilities = torch.softmax(edge_logits, dim=-1)
    if settings.selection == "final":
        finals = _valid_actions(predicted, discrete).view(shape)
        return best_candidates(critics, critic_inputs, finals)
    return _valid_actions(executed_actions(predicted, batch, settings.chains), discrete)


def _valid_actions(predicted: torch.Tensor, discrete: bool) -> torch.Tensor:
    """Predictions ``(..., d)`` as actions: clipped to ``[-1, 1]``, or one-hot argmax vectors."""
    if discrete:
        return one_hot_actions(decode_one_hot(predicted), predicted.shape[-1])
    return predicted.clamp(-1.0, 1.0)


class EdgeChain:
    """The edges of a reverse chain: slots from the prior, then from the edge posterior; or, without
    edge diffusion, the k-NN graph throughout.

    The posterior's matrices for every step come from one batched kernel evaluation
    (:meth:`EdgeDiffusion.reverse_kernels`), so a step costs a gather, a product and a draw.

    Args:
        processes: the noise processes.
        graph: the coordination graph of the ``B`` environments' observations.
        copies: chains per environment.
        steps: the chain's steps ``K = k_0 > ... > k_m = 0``.
        generator: the random stream.
    """

    def __init__(
        self,
        processes: GraphDiffusion,
        graph: CoordinationGraph,
        copies: int,
        steps: list[int],
        generator: RandomStream,
    ) -> None:
        self.generator = generator
        if processes.edge_diffusion:
            process = processes.edges(graph, copies)
            self.kernels = process.reverse_kernels(steps)
            self.slots = process.sample_prior(graph.neighbours.shape[-1], generator)
            self.adjacency = slot_adjacency(self.slots)
        else:
            self.kernels = None
            self.adjacency = graph.symmetric_adjacency.repeat_interleave(copies, dim=0)
        """float ``(B * copies, n, n)``: the symmetric adjacency the denoiser reads now."""

    def step(self, edge_logits: torch.Tensor, index: int) -> None:
        """Moves the slots from ``k_index`` to ``k_{index + 1}`` given the denoiser's edge logits
        ``(B * copies, n, n)``."""
        if self.kernels is None:
            return
        weights = posterior_weights(
            self.kernels.transitions[index],
            self.kernels.cumulatives[index],
            self.slots,
            torch.softmax(edge_logits, dim=-1),
        )
        self.slots = sample_categorical(weights, self.generator)
        self.adjacency = slot_adjacency(self.slots)


def _update_nodes(
    processes: GraphDiffusion,
    node_update: str,
    nodes: torch.Tensor,
    predicted: torch.Tensor,
    step: int,
    earlier: int,
    neighbours: torch.Tensor,
    generator: RandomStream,
) -> torch.Tensor:
    """The nodes at step ``earlier``; DDPM's ``Sigma_i`` comes from the predicted actions."""
    if node_update == "replace":
        return predicted
    if node_update == "ddim":
        return processes.nodes.ddim_step(nodes, predicted, step, earlier)
    factor = processes.nodes.noise_factor(predicted, neighbours)
    return processes.nodes.ddpm_step(nodes, predicted, step, factor, earlier, generator)
