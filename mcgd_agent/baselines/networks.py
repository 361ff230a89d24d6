"""The baselines' per-agent networks: deterministic actors, decentralised twin critics and
diffusion denoisers.

Each holds one small MLP per agent (two hidden ReLU layers unless set otherwise: Diffusion-QL's
have three Mish layers), all agents' MLPs evaluated together
by batched matrix products (:class:`data_tools.common.ensembles.EnsembleMLP`). Each reads raw
observations through its :class:`ObservationNormalizer`, whose buffers travel in its state dict.

>>> actors = AgentActors(num_agents=3, obs_dim=6, act_dim=2, hidden_dim=16)
>>> actions = actors(torch.randn(5, 3, 6))
>>> tuple(actions.shape), bool(actions.abs().max() <= 1)
((5, 3, 2), True)
>>> critics = DecentralisedCritics(num_agents=3, obs_dim=6, act_dim=2, hidden_dim=16)
>>> tuple(critics(critics.inputs(torch.randn(5, 3, 6)), actions).shape)
(2, 5, 3)
"""

from __future__ import annotations

import torch
from torch import nn

from data_tools.common.ensembles import EnsembleLinear, EnsembleMLP
from mcgd_agent.networks.critics import AgentCritics
from mcgd_agent.networks.denoiser import SinusoidalStepEmbedding
from mcgd_agent.networks.normalization import ObservationNormalizer

STEP_EMBEDDING_DIM = 16
"""Width of the diffusion-step embedding of the denoisers (Diffusion-QL's ``t_dim``)."""


def leading_members(ensemble: EnsembleMLP, inputs: torch.Tensor) -> torch.Tensor:
    """The first ``m`` MLPs of ``ensemble`` on ``inputs (m, M, in)`` -> ``(m, M, out)``; the
    other members are not evaluated."""
    members = inputs.shape[0]
    hidden = inputs
    for layer in ensemble.layers:
        if isinstance(layer, EnsembleLinear):
            hidden = torch.baddbmm(layer.bias[:members], hidden, layer.weight[:members])
        else:
            hidden = layer(hidden)
    return hidden


class AgentMLPs(nn.Module):
    """One MLP per agent on its standardised observation and ``extra_dim`` further features.

    Args:
        num_agents, obs_dim, act_dim: ``n``, the per-agent observation size and ``d``.
        hidden_dim: width of the hidden layers.
        normalizer: observation standardisation; identity if ``None``.
        extra_dim: entries read beside the observation.
        hidden_layers, activation: depth and activation
            (:class:`data_tools.common.ensembles.EnsembleMLP`).
    """

    def __init__(
        self,
        num_agents: int,
        obs_dim: int,
        act_dim: int,
        hidden_dim: int = 256,
        normalizer: ObservationNormalizer | None = None,
        extra_dim: int = 0,
        hidden_layers: int = 2,
        activation: str = "relu",
    ) -> None:
        super().__init__()
        self.act_dim = act_dim
        self.normalizer = normalizer or ObservationNormalizer.identity(obs_dim)
        self.net = EnsembleMLP(
            num_agents, obs_dim + extra_dim, hidden_dim, act_dim, hidden_layers, activation
        )

    def outputs(self, observations: torch.Tensor, *extra: torch.Tensor) -> torch.Tensor:
        """``observations (B, n, obs_dim)`` (raw) and ``extra`` features ``(B, n, .)`` ->
        float ``(B, n, d)``, unbounded."""
        inputs = torch.cat([self.normalizer(observations), *extra], dim=-1)
        return self.net(inputs.transpose(0, 1)).transpose(0, 1)

    def bounded(self, observations: torch.Tensor, *extra: torch.Tensor) -> torch.Tensor:
        """:meth:`outputs` through ``tanh``: float ``(B, n, d)`` in ``[-1, 1]``."""
        return torch.tanh(self.outputs(observations, *extra))


class AgentActors(AgentMLPs):
    """One deterministic policy ``pi_i(o_i)`` per agent (arguments as :class:`AgentMLPs`)."""

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """``observations (B, n, obs_dim)``, raw -> actions float ``(B, n, d)`` in ``[-1, 1]``."""
        return self.bounded(observations)


class DecentralisedCritics(AgentCritics):
    """Twin critics ``Q1_i, Q2_i(o_i, a_i)`` per agent, reading the agent's own observation only.

    They are :class:`AgentCritics` whose input is ``o_i`` instead of a neighbourhood mean, so
    they share its batched evaluation, ``min_q`` and :func:`mcgd_agent.networks.critics.td_target`
    (arguments as :class:`AgentMLPs`, without ``extra_dim``).
    """

    def __init__(
        self,
        num_agents: int,
        obs_dim: int,
        act_dim: int,
        hidden_dim: int = 256,
        normalizer: ObservationNormalizer | None = None,
        hidden_layers: int = 2,
        activation: str = "relu",
    ) -> None:
        super().__init__(
            num_agents,
            obs_dim,
            act_dim,
            hidden_dim,
            own_observation=False,
            normalizer=normalizer,
            hidden_layers=hidden_layers,
            activation=activation,
        )

    def inputs(
        self, observations: torch.Tensor, neighbours: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Agent ``i``'s standardised observation, float ``(B, n, obs_dim)``; ``neighbours`` is
        not read (it keeps :meth:`AgentCritics.inputs`' signature)."""
        return self.normalizer(observations)

    def first_head(self, inputs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``Q1_i`` alone, at half the cost of both heads.

        Args:
            inputs: float ``(..., n, obs_dim)`` from :meth:`inputs` (any leading dimensions).
            actions: float ``(..., n, d)``, the same leading dimensions.

        Returns:
            float ``(..., n)``, equal to ``self(inputs, actions)[0]``.
        """
        leading = inputs.shape[:-2]
        joint = torch.cat([inputs, actions], dim=-1).reshape(
            -1, self.num_agents, inputs.shape[-1] + actions.shape[-1]
        )
        q = leading_members(self.net, joint.transpose(0, 1)).squeeze(-1)  # (n, M): twin 1's
        return q.transpose(0, 1).reshape(*leading, self.num_agents)


class AgentDenoisers(AgentMLPs):
    """One denoiser ``f_i(a_k, k, o_i)`` per agent (Diffusion-QL's MLP, conditioned on the
    agent's own observation): it predicts the noise ``z`` of ``a_k`` (Diffusion-QL's
    ``predict_epsilon``, unbounded), or the clean action (x0, in ``[-1, 1]``).

    Args:
        num_agents, obs_dim, act_dim: ``n``, the per-agent observation size and ``d``.
        hidden_dim: width of the hidden layers.
        normalizer: observation standardisation; identity if ``None``.
        predicts_noise: predict ``z`` instead of the clean action.
        hidden_layers, activation: depth and activation
            (:class:`data_tools.common.ensembles.EnsembleMLP`).
    """

    def __init__(
        self,
        num_agents: int,
        obs_dim: int,
        act_dim: int,
        hidden_dim: int = 256,
        normalizer: ObservationNormalizer | None = None,
        predicts_noise: bool = False,
        hidden_layers: int = 2,
        activation: str = "relu",
    ) -> None:
        extra_dim = act_dim + STEP_EMBEDDING_DIM
        super().__init__(
            num_agents,
            obs_dim,
            act_dim,
            hidden_dim,
            normalizer,
            extra_dim,
            hidden_layers,
            activation,
        )
        self.predicts_noise = predicts_noise
        self.step_embedding = SinusoidalStepEmbedding(STEP_EMBEDDING_DIM)

    def forward(
        self, noisy_actions: torch.Tensor, steps: torch.Tensor, observations: torch.Tensor
    ) -> torch.Tensor:
        """The predicted noise, or the predicted clean actions.

        Args:
            noisy_actions: float ``(B, n, d)``, ``a_k``.
            steps: long ``(B,)``, ``k`` of each transition.
            observations: float ``(B, n, obs_dim)``, raw.

        Returns:
            float ``(B, n, d)``: ``z_hat``, or ``a_hat_0`` in ``[-1, 1]``.
        """
        step_features = self.step_embedding(steps).unsqueeze(1)
        step_features = step_features.expand(-1, observations.shape[1], -1)
        head = self.outputs if self.predicts_noise else self.bounded
        return head(observations, noisy_actions, step_features)
