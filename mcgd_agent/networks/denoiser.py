"""The graph denoiser ``f_theta``: a graph transformer from a noisy coordination graph to its
clean edges and actions (paper section 4.2). It is only a network; the noise lives in
:mod:`mcgd_agent.diffusion.edge_diffusion` and :mod:`mcgd_agent.diffusion.node_diffusion`.

Inputs of ``B`` graphs of ``n`` agents at diffusion step ``k``:

- noisy actions ``a_k (B, n, d)``;
- the noisy symmetric adjacency ``E_k (B, n, n)`` (0/1, zero diagonal);
- the observations ``(B, n, obs_dim)``, encoded once by :meth:`GraphDenoiser.encode`: every
  observation goes through one shared MLP ``phi``, and agent ``i`` reads ``phi(o_i)`` beside the
  mean of ``phi(o_j)`` over its neighbours in ``E_k`` (the paper's average observation);
- the step ``k``, as a sinusoidal embedding (:meth:`GraphDenoiser.embed_steps`; a sampler
  embeds all its steps once).

Edges steer the attention: agent ``i`` attends only to itself and its neighbours in ``E_k``,
with one learned logit bias per head for "self" and for "neighbour". Outputs:

- clean-edge logits ``(B, n, n)``, the diagonal ``-inf``; ``softmax`` over the last dimension is
  ``p_hat_i(j)``, the probability that a clean slot of ``i`` points at ``j``. The edge head
  reads the transformer's node features through a bilinear form, the noisy edge ``E_k[i, j]`` and
  the observation distance ``|o_i - o_j|`` (the quantity the clean k-NN graph is built from),
  each with a learned weight. It reads the node features *detached*: ``L_ce`` trains the edge
  head only, so it does not compete with the actions for the shared layers (with it, the action
  error on Spread stalls at twice its level for hundreds of steps; docs/agent.md);
- clean actions ``(B, n, d)``, ``tanh``-bounded for continuous actions.

The modules hold the parameters (and name them in checkpoints); the computation runs through
their maps (:meth:`GraphDenoiser.weights`, :mod:`mcgd_agent.networks.layer_weights`), which a
reverse chain takes once for all its steps, together with the observations' encoding.

>>> net = GraphDenoiser(num_agents=3, obs_dim=6, act_dim=2)
>>> encoding, step = net.encode(torch.randn(4, 3, 6)), net.embed_steps(torch.tensor([7]))
>>> logits, actions = net(torch.randn(4, 3, 2), torch.ones(4, 3, 3) - torch.eye(3), encoding, step)
>>> tuple(logits.shape), tuple(actions.shape), bool(actions.abs().max() <= 1)
((4, 3, 3), (4, 3, 2), True)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from mcgd_agent.networks.layer_weights import Affine, Norm
from mcgd_agent.networks.normalization import ObservationNormalizer


class ObservationEncoding(NamedTuple):
    """Everything the denoiser computes from the observations alone, once per reverse chain.

    The input layer is linear in ``[a_k, phi(o_i), mean_j phi(o_j)]``, so its observation terms
    are projected here and a step only adds the action term and the pooling of the projected
    neighbour features (the mean commutes with the projection).

    Attributes:
        own_input: float ``(B, n, hidden_dim)``, ``W_own phi(o_i) + b`` of the input layer.
        neighbour_input: float ``(B, n, hidden_dim)``, ``W_neighbour phi(o_i)``, pooled over
            each agent's neighbours at every step.
        distance_logits: float ``(B, n, n)``, ``-scale * |o_i - o_j|`` of the raw observations,
            ``-inf`` on the diagonal: the observation term of the clean-edge logits.
    """

    own_input: torch.Tensor
    neighbour_input: torch.Tensor
    distance_logits: torch.Tensor

    def repeat_interleave(self, copies: int) -> ObservationEncoding:
        """Each graph repeated ``copies`` times, copies adjacent (one per chain)."""
        if copies == 1:
            return self
        return ObservationEncoding(*(part.repeat_interleave(copies, dim=0) for part in self))


class SinusoidalStepEmbedding(nn.Module):
    """``k -> MLP([sin(k w_j), cos(k w_j)])`` with geometric frequencies ``w_j``, as in DDPM.

    Args:
        dim: output width (even).
    """

    def __init__(self, dim: int) -> None:
        super().__init__()
        half = max(dim // 2, 1)
        frequencies = torch.exp(-math.log(10_000.0) * torch.arange(half) / half)
        self.register_buffer("frequencies", frequencies)
        self.mlp = nn.Sequential(nn.Linear(2 * half, 2 * dim), nn.SiLU(), nn.Linear(2 * dim, dim))

    def forward(self, steps: torch.Tensor) -> torch.Tensor:
        """``steps``: long ``(B,)`` -> float ``(B, dim)``."""
        angles = steps.to(self.frequencies.dtype).unsqueeze(-1) * self.frequencies
        return self.mlp(torch.cat([angles.sin(), angles.cos()], dim=-1))


class GraphAttentionLayer(nn.Module):
    """A pre-norm transformer layer whose attention is restricted by an additive mask.

    Args:
        dim: node feature width.
        num_heads: attention heads (dividing ``dim``).
    """

    def __init__(self, dim: int, num_heads: int) -> None:
        super().__init__()
        self.num_heads = num_heads
        self.attention_norm = nn.LayerNorm(dim)
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)
        self.ffn_norm = nn.LayerNorm(dim)
        self.ffn = nn.Sequential(nn.Linear(dim, 2 * dim), nn.SiLU(), nn.Linear(2 * dim, dim))

    def weights(self) -> LayerWeights:
        """This layer's maps (see :mod:`mcgd_agent.networks.layer_weights`)."""
        first, _, second = self.ffn
        return LayerWeights(
            Norm.of(self.attention_norm),
            Affine.of(self.qkv),
            Affine.of(self.out),
            Norm.of(self.ffn_norm),
            Affine.of(first),
            Affine.of(second),
            self.num_heads,
        )

    def forward(self, nodes: torch.Tensor, attention_bias: torch.Tensor) -> torch.Tensor:
        """``nodes (B, n, dim)``, ``attention_bias (B or 1, heads, n, n)`` (``-inf``: none)."""
        return self.weights()(nodes, attention_bias)


class LayerWeights(NamedTuple):
    """The maps of a :class:`GraphAttentionLayer`, and the layer's computation."""

    attention_norm: Norm
    qkv: Affine
    out: Affine
    ffn_norm: Norm
    ffn_in: Affine
    ffn_out: Affine
    num_heads: int

    def __call__(self, nodes: torch.Tensor, attention_bias: torch.Tensor) -> torch.Tensor:
        """``nodes (B, n, dim)``, ``attention_bias (B or 1, heads, n, n)`` -> ``(B, n, dim)``."""
        batch, num_agents, dim = nodes.shape
        qkv = self.qkv(self.attention_norm(nodes))
        qkv = qkv.view(batch, num_agents, 3, self.num_heads, dim // self.num_heads)
        query, key, value = qkv.permute(2, 0, 3, 1, 4)
        mixed = F.scaled_dot_product_attention(query, key, value, attn_mask=attention_bias)
        nodes = nodes + self.out(mixed.transpose(1, 2).reshape(batch, num_agents, dim))
        return nodes + self.ffn_out(F.silu(self.ffn_in(self.ffn_norm(nodes))))


class GraphDenoiser(nn.Module):
    """``f_theta(a_k, E_k, O, k) -> (clean-edge logits, clean actions)``; see the module docs.

    Args:
        num_agents: ``n`` (the size of the one-hot agent index).
        obs_dim: per-agent observation size.
        act_dim: ``d``, per-agent action size (the number of actions if discrete).
        hidden_dim: feature width.
        num_layers: graph-transformer layers.
        num_heads: attention heads per layer.
        agent_ids: append the one-hot index of each agent to its observation before ``phi``.
        bounded_actions: ``tanh`` on the predicted actions (continuous actions in ``[-1, 1]``);
            off for one-hot discrete actions.
        normalizer: observation standardisation; identity if ``None``.
        detached_edge_head: the edge head reads the node features detached, so ``L_ce``
            trains the edge head alone; off lets ``L_ce`` train the shared layers too.
    """

    def __init__(
        self,
        num_agents: int,
        obs_dim: int,
        act_dim: int,
        hidden_dim: int = 64,
        num_layers: int = 2,
        num_heads: int = 4,
        agent_ids: bool = True,
        bounded_actions: bool = True,
        normalizer: ObservationNormalizer | None = None,
        detached_edge_head: bool = True,
    ) -> None:
        super().__init__()
        self.num_agents = num_agents
        self.detached_edge_head = detached_edge_head
        self.num_heads = num_heads
        self.action_dim = act_dim
        self.bounded_actions = bounded_actions
        self.normalizer = normalizer or ObservationNormalizer.identity(obs_dim)
        self.agent_ids = agent_ids
        encoder_input = obs_dim + (num_agents if agent_ids else 0)
        self.observation_encoder = nn.Sequential(
            nn.Linear(encoder_input, hidden_dim), nn.SiLU(), nn.Linear(hidden_dim, hidden_dim)
        )
        self.input = nn.Linear(act_dim + 2 * hidden_dim, hidden_dim)
        self.step_embedding = SinusoidalStepEmbedding(hidden_dim)
        self.self_bias = nn.Parameter(torch.zeros(num_heads))
        self.neighbour_bias = nn.Parameter(torch.zeros(num_heads))
        self.layers = nn.ModuleList(
            GraphAttentionLayer(hidden_dim, num_heads) for _ in range(num_layers)
        )
        self.output_norm = nn.LayerNorm(hidden_dim)
        self.action_head = nn.Linear(hidden_dim, act_dim)
        self.edge_query = nn.Linear(hidden_dim, hidden_dim)
        self.edge_key = nn.Linear(hidden_dim, hidden_dim)
        self.edge_input_weight = nn.Parameter(torch.zeros(()))
        self.edge_distance_log_scale = nn.Parameter(torch.zeros(()))

    def encode(self, observations: torch.Tensor) -> ObservationEncoding:
        """The observation terms of every prediction on ``observations (B, n, obs_dim)``.

        Observations do not change along a reverse chain, so a sampler encodes them once.
        """
        inputs = self.normalizer(observations)
        num_agents = observations.shape[1]
        if self.agent_ids:
            self._check_agent_count(num_agents)
            identity = torch.eye(self.num_agents, dtype=inputs.dtype, device=inputs.device)
            inputs = torch.cat([inputs, identity.expand(*inputs.shape[:-2], -1, -1)], dim=-1)
        features = self.observation_encoder(inputs)
        hidden_dim = features.shape[-1]
        own_columns = slice(self.action_dim, self.action_dim + hidden_dim)
        neighbour_columns = slice(self.action_dim + hidden_dim, None)
        scaled = -self.edge_distance_log_scale.exp() * torch.cdist(observations, observations)
        eye = torch.eye(num_agents, dtype=torch.bool, device=observations.device)
        return ObservationEncoding(
            own_input=Affine.of(self.input, own_columns)(features) + self.input.bias,
            neighbour_input=Affine.of(self.input, neighbour_columns)(features),
            distance_logits=scaled.masked_fill(eye, float("-inf")),
        )

    def embed_steps(self, steps: torch.Tensor) -> torch.Tensor:
        """The embedding of diffusion steps: long ``(S,) -> (S, hidden_dim)``."""
        return self.step_embedding(steps)

    def forward(
        self,
        noisy_actions: torch.Tensor,
        adjacency: torch.Tensor,
        observations: ObservationEncoding,
        step_features: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One denoising prediction; see :meth:`DenoiserWeights.__call__` for the arguments.

        A reverse chain calls :meth:`weights` once and the result at every step instead, which
        skips these shape checks and the setting up of the maps.
        """
        self._check_inputs(noisy_actions, adjacency, observations.own_input)
        weights = self.weights(noisy_actions.shape[1])
        return weights(noisy_actions, adjacency, observations, step_features)

    def weights(self, num_agents: int) -> DenoiserWeights:
        """The denoiser's maps for predictions on graphs of ``num_agents`` agents."""
        eye = torch.eye(num_agents, dtype=torch.bool, device=self.self_bias.device)
        self_attention = (eye * self.self_bias.view(-1, 1, 1)).masked_fill(~eye, float("-inf"))
        return DenoiserWeights(
            action_input=Affine.of(self.input, slice(None, self.action_dim)),
            layers=tuple(layer.weights() for layer in self.layers),
            output_norm=Norm.of(self.output_norm),
            action_head=Affine.of(self.action_head),
            edge_projection=Affine.stacked(self.edge_query, self.edge_key),
            edge_input_weight=self.edge_input_weight,
            self_attention=self_attention,
            neighbour_attention=self.neighbour_bias.view(-1, 1, 1),
            bounded_actions=self.bounded_actions,
            detached_edge_head=self.detached_edge_head,
        )

    def _check_agent_count(self, num_agents: int) -> None:
        if num_agents != self.num_agents:
            raise ValueError(
                f"this denoiser reads the indices of {self.num_agents} agents, got {num_agents}."
            )

    def _check_inputs(
        self, noisy_actions: torch.Tensor, adjacency: torch.Tensor, features: torch.Tensor
    ) -> None:
        batch, num_agents, _ = noisy_actions.shape
        if self.agent_ids:
            self._check_agent_count(num_agents)
        if adjacency.shape != (batch, num_agents, num_agents):
            raise ValueError(
                f"adjacency must have shape ({batch}, {num_agents}, {num_agents}), "
                f"got {tuple(adjacency.shape)}."
            )
        if features.shape[:2] != (batch, num_agents):
            raise ValueError(
                f"the observation encoding is for shape {tuple(features.shape[:2])}, not "
                f"({batch}, {num_agents}); encode these observations with encode()."
            )


class DenoiserWeights(NamedTuple):
    """A :class:`GraphDenoiser`'s maps for graphs of ``n`` agents, and its prediction.

    Attributes:
        action_input: the input layer's columns reading the noisy actions.
        layers: the graph-transformer layers.
        output_norm, action_head: the action output.
        edge_projection: the edge head's query and key maps, side by side.
        edge_input_weight: scalar, the weight of the noisy edge in the edge logits.
        self_attention: float ``(heads, n, n)``, each head's self bias on the diagonal, ``-inf``
            elsewhere.
        neighbour_attention: float ``(heads, 1, 1)``, each head's neighbour bias.
        bounded_actions: ``tanh`` on the actions.
        detached_edge_head: the edge head reads the node features detached.
    """

    action_input: Affine
    layers: tuple[LayerWeights, ...]
    output_norm: Norm
    action_head: Affine
    edge_projection: Affine
    edge_input_weight: torch.Tensor
    self_attention: torch.Tensor
    neighbour_attention: torch.Tensor
    bounded_actions: bool
    detached_edge_head: bool

    def __call__(
        self,
        noisy_actions: torch.Tensor,
        adjacency: torch.Tensor,
        observations: ObservationEncoding,
        step_features: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One denoising prediction.

        Args:
            noisy_actions: float ``(B, n, d)``, ``a_k``.
            adjacency: float ``(B, n, n)``, the noisy symmetric adjacency ``E_k`` (0/1, zero
                diagonal).
            observations: the :meth:`GraphDenoiser.encode` output of the observations.
            step_features: float ``(B, hidden_dim)``, or ``(1, hidden_dim)`` for a step shared by
                the batch, from :meth:`GraphDenoiser.embed_steps`.

        Returns:
            ``edge_logits`` float ``(B, n, n)`` (diagonal ``-inf``) and ``clean_actions``
            float ``(B, n, d)``.
        """
        degree = adjacency.sum(-1, keepdim=True).clamp_min(1.0)
        nodes = observations.own_input + adjacency @ observations.neighbour_input / degree
        nodes = nodes + self.action_input(noisy_actions) + step_features.unsqueeze(1)
        # Agent i attends to itself and to its neighbours: (B, heads, n, n).
        edges = adjacency.unsqueeze(1)
        attention_bias = torch.where(edges > 0, self.neighbour_attention, self.self_attention)
        for layer in self.layers:
            nodes = layer(nodes, attention_bias)
        nodes = self.output_norm(nodes)
        actions = self.action_head(nodes)
        if self.bounded_actions:
            actions = torch.tanh(actions)
        edge_nodes = nodes.detach() if self.detached_edge_head else nodes
        return self._edge_logits(edge_nodes, adjacency, observations), actions

    def _edge_logits(
        self, nodes: torch.Tensor, adjacency: torch.Tensor, observations: ObservationEncoding
    ) -> torch.Tensor:
        query, key = self.edge_projection(nodes).chunk(2, dim=-1)
        logits = query @ key.transpose(-1, -2) / math.sqrt(query.shape[-1])
        return logits + self.edge_input_weight * adjacency + observations.distance_logits
