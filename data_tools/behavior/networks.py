"""Actors and critics of the behaviour-policy trainer, one small MLP per agent, all agents'
MLPs evaluated together by batched matrix products."""

from __future__ import annotations

import torch
from torch import nn

from data_tools.common.ensembles import EnsembleMLP


def actor_inputs(
    observations: torch.Tensor,
    states: torch.Tensor,
    centralised: bool,
    num_actors: int | None = None,
) -> torch.Tensor:
    """What each actor reads: its observation ``(B, N, obs_dim)``, or for centralised actors
    the global state repeated for every actor ``(B, num_actors, state_dim)`` (``num_actors``
    defaults to the ``N`` of ``observations``)."""
    if centralised:
        return states.unsqueeze(1).expand(-1, num_actors or observations.shape[1], -1)
    return observations


class Actors(nn.Module):
    """One deterministic tanh policy per agent.

    ``inputs (B, N, in_dim)`` (each agent's observation, or the state repeated for a
    centralised actor) -> ``actions (B, N, act_dim)`` in ``[-1, 1]``.
    """

    def __init__(self, num_agents: int, in_dim: int, act_dim: int, hidden_dim: int):
        super().__init__()
        self.net = EnsembleMLP(num_agents, in_dim, hidden_dim, act_dim)

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(inputs.transpose(0, 1))).transpose(0, 1)


class TwinCritics(nn.Module):
    """Two centralised Q functions per agent on (global state, joint action).

    ``state (B, state_dim)``, ``actions (B, N, act_dim)`` -> ``q (2, B, N)``.
    """

    def __init__(self, num_agents: int, state_dim: int, act_dim: int, hidden_dim: int):
        super().__init__()
        self.num_agents = num_agents
        self.net = EnsembleMLP(2 * num_agents, state_dim + num_agents * act_dim, hidden_dim, 1)

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        joint = torch.cat([state, actions.flatten(1)], dim=-1)
        members = joint.unsqueeze(0).expand(2 * self.num_agents, -1, -1)
        q = self.net(members).squeeze(-1)  # (2N, B)
        return q.view(2, self.num_agents, -1).transpose(1, 2)
