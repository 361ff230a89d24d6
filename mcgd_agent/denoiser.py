"""The graph denoiser ``f_theta``: a graph transformer from a noisy coordination graph to its
clean edges and actions (paper section 4.2). It is only a network; the noise lives in
:mod:`mcgd_agent.edge_diffusion` and :mod:`mcgd_agent.node_diffusion`.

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

from mcgd_agent.normalization import ObservationNormalizer


class ObservationEncoding(NamedTuple):
    """What the denoiser reads of the observations, computed once per reverse chain.

    Attributes:
        features: float ``(B, n, hidden_dim)``, ``phi(o_i)``.
        distances: float ``(B, n, n)``, ``|o_i - o_j|`` of the raw observations.
    """

    features: torch.Tensor
    distances: torch.Tensor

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

    def forward(self, nodes: torch.Tensor, attention_bias: torch.Tensor) -> torch.Tensor:
        """``nodes (B, n, dim)``, ``attention_bias (B, heads, n, n)`` (``-inf`` = no attention)."""
        batch, num_agents, dim = nodes.shape
        qkv = self.qkv(self.attention_norm(nodes))
        qkv = qkv.view(batch, num_agents, 3, self.num_heads, dim // self.num_heads)
        query, key, value = qkv.permute(2, 0, 3, 1, 4)
        mixed = F.scaled_dot_product_attention(query, key, value, attn_mask=attention_bias)
        nodes = nodes + self.out(mixed.transpose(1, 2).reshape(batch, num_agents, dim))
        return nodes + self.ffn(self.ffn_norm(nodes))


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
    ) -> None:
        super().__init__()
        self.num_agents = num_agents
        self.num_heads = num_heads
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
        """``phi(o_i)`` and ``|o_i - o_j|`` of ``observations (B, n, obs_dim)``.

        Observations do not change along a reverse chain, so a sampler encodes them once.
        """
        inputs = self.normalizer(observations)
        if self.agent_ids:
            self._check_agent_count(observations.shape[1])
            identity = torch.eye(self.num_agents, dtype=inputs.dtype, device=inputs.device)
            inputs = torch.cat([inputs, identity.expand(*inputs.shape[:-2], -1, -1)], dim=-1)
        distances = torch.cdist(observations, observations)
        return ObservationEncoding(self.observation_encoder(inputs), distances)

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
        """One denoising prediction.

        Args:
            noisy_actions: float ``(B, n, d)``, ``a_k``.
            adjacency: float ``(B, n, n)``, the noisy symmetric adjacency ``E_k``.
            observations: the :meth:`encode` output of the observations.
            step_features: float ``(B, hidden_dim)``, or ``(1, hidden_dim)`` for a step shared by
                the batch, from :meth:`embed_steps`.

        Returns:
            ``edge_logits`` float ``(B, n, n)`` (diagonal ``-inf``) and ``clean_actions``
            float ``(B, n, d)``.
        """
        num_agents = noisy_actions.shape[1]
        features = observations.features
        self._check_inputs(noisy_actions, adjacency, features)
        degree = adjacency.sum(-1, keepdim=True).clamp_min(1.0)
        pooled = adjacency @ features / degree
        nodes = self.input(torch.cat([noisy_actions, features, pooled], dim=-1))
        nodes = nodes + step_features.unsqueeze(1)
        eye = torch.eye(num_agents, dtype=adjacency.dtype, device=adjacency.device)
        attention_bias = self._attention_bias(adjacency, eye)
        for layer in self.layers:
            nodes = layer(nodes, attention_bias)
        nodes = self.output_norm(nodes)
        actions = self.action_head(nodes)
        if self.bounded_actions:
            actions = torch.tanh(actions)
        edge_logits = self._edge_logits(nodes.detach(), adjacency, observations.distances, eye)
        return edge_logits, actions

    def _attention_bias(self, adjacency: torch.Tensor, eye: torch.Tensor) -> torch.Tensor:
        """``(B, heads, n, n)``: the self / neighbour bias where ``i`` may attend, else ``-inf``."""
        edges = adjacency.unsqueeze(1)
        bias = edges * self.neighbour_bias.view(-1, 1, 1) + eye * self.self_bias.view(-1, 1, 1)
        return bias.masked_fill((edges + eye) <= 0, float("-inf"))

    def _edge_logits(
        self,
        nodes: torch.Tensor,
        adjacency: torch.Tensor,
        distances: torch.Tensor,
        eye: torch.Tensor,
    ) -> torch.Tensor:
        query, key = self.edge_query(nodes), self.edge_key(nodes)
        logits = query @ key.transpose(-1, -2) / math.sqrt(nodes.shape[-1])
        logits = logits + self.edge_input_weight * adjacency
        logits = logits - self.edge_distance_log_scale.exp() * distances
        return logits.masked_fill(eye.bool(), float("-inf"))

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
