"""Per-agent twin Q functions ``Q_phi_i(o_bar_i, a_i)`` (paper Eq. 15) and their TD target.

Agent ``i``'s critics read ``o_bar_i``, the mean standardised observation of ``i`` and its
k-NN neighbours (its closed neighbourhood), optionally beside its own standardised observation,
and its own action. Every agent has its own two networks; all ``2 n`` are evaluated together by
batched matrix products (:class:`data_tools.common.ensembles.EnsembleMLP`).

>>> critics = AgentCritics(num_agents=3, obs_dim=6, act_dim=2)
>>> observations = torch.randn(5, 3, 6)
>>> neighbours = torch.tensor([[1, 2], [0, 2], [0, 1]]).expand(5, 3, 2)
>>> tuple(critics(critics.inputs(observations, neighbours), torch.zeros(5, 3, 2)).shape)
(2, 5, 3)
"""

from __future__ import annotations

import torch
from torch import nn

from data_tools.common.ensembles import EnsembleMLP
from mcgd_agent.diffusion.graph import select_agents
from mcgd_agent.networks.normalization import ObservationNormalizer


def neighbourhood_mean(values: torch.Tensor, neighbours: torch.Tensor) -> torch.Tensor:
    """The mean of ``values`` over each agent and its neighbours.

    Args:
        values: float ``(B, n, f)``, one row per agent.
        neighbours: long ``(B, n, k)``, the k-NN slots.

    Returns:
        float ``(B, n, f)``: row ``i`` is ``(values_i + sum_{j in N(i)} values_j) / (k + 1)``.
    """
    total = values + select_agents(values, neighbours).sum(dim=2)
    return total / (neighbours.shape[-1] + 1)


class AgentCritics(nn.Module):
    """Two Q networks per agent (two hidden ReLU layers each by default).

    Args:
        num_agents: ``n``.
        obs_dim: per-agent observation size.
        act_dim: ``d``.
        hidden_dim: width of the hidden layers.
        own_observation: the input holds ``o_i`` beside ``o_bar_i``.
        normalizer: observation standardisation; identity if ``None``.
        hidden_layers, activation: depth and activation of each Q network
            (:class:`data_tools.common.ensembles.EnsembleMLP`).
    """

    def __init__(
        self,
        num_agents: int,
        obs_dim: int,
        act_dim: int,
        hidden_dim: int = 256,
        own_observation: bool = True,
        normalizer: ObservationNormalizer | None = None,
        hidden_layers: int = 2,
        activation: str = "relu",
    ) -> None:
        super().__init__()
        self.num_agents = num_agents
        self.own_observation = own_observation
        self.normalizer = normalizer or ObservationNormalizer.identity(obs_dim)
        input_dim = obs_dim * (2 if own_observation else 1) + act_dim
        self.net = EnsembleMLP(2 * num_agents, input_dim, hidden_dim, 1, hidden_layers, activation)

    def inputs(self, observations: torch.Tensor, neighbours: torch.Tensor) -> torch.Tensor:
        """What agent ``i``'s critics read besides its action.

        Args:
            observations: float ``(B, n, obs_dim)``, raw.
            neighbours: long ``(B, n, k)``, the k-NN slots of ``observations``.

        Returns:
            float ``(B, n, obs_dim)`` (``o_bar_i``) or ``(B, n, 2 obs_dim)`` (``[o_i, o_bar_i]``).
        """
        standardised = self.normalizer(observations)
        mean = neighbourhood_mean(standardised, neighbours)
        return torch.cat([standardised, mean], dim=-1) if self.own_observation else mean

    def forward(self, inputs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Both Q values of every agent.

        Args:
            inputs: float ``(..., n, f)`` from :meth:`inputs` (any leading dimensions).
            actions: float ``(..., n, d)``, the same leading dimensions.

        Returns:
            float ``(2, ..., n)``: ``[0]`` is ``Q1_i``, ``[1]`` is ``Q2_i``.
        """
        if inputs.shape[-2] != self.num_agents:
            raise ValueError(
                f"these critics belong to {self.num_agents} agents, got inputs for "
                f"{inputs.shape[-2]}."
            )
        leading = inputs.shape[:-2]
        joint = torch.cat([inputs, actions], dim=-1).reshape(
            -1, self.num_agents, inputs.shape[-1] + actions.shape[-1]
        )
        members = joint.transpose(0, 1).repeat(2, 1, 1)  # (2n, M, f): twin 1's agents, twin 2's
        q = self.net(members).squeeze(-1).view(2, self.num_agents, -1).transpose(1, 2)
        return q.reshape(2, *leading, self.num_agents)

    def min_q(self, inputs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``min(Q1_i, Q2_i)``: float ``(..., n)``."""
        return self(inputs, actions).min(dim=0).values


def td_target(
    rewards: torch.Tensor,
    terminations: torch.Tensor,
    next_q: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    """``y_i = r_i + gamma (1 - terminated) Q'_i(o_bar'_i, a'_i)`` for every agent.

    A truncated transition (time limit) is not terminated, so it bootstraps.

    Args:
        rewards: float ``(B, n)``, per-agent rewards (already scaled).
        terminations: bool or float ``(B,)``.
        next_q: float ``(B, n)``, e.g. the target critics' ``min(Q1', Q2')`` at the next step.
        gamma: the discount.

    Returns:
        float ``(B, n)``.
    """
    alive = 1.0 - terminations.to(rewards.dtype).unsqueeze(-1)
    return rewards + gamma * alive * next_q
