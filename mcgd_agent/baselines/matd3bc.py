"""MATD3+BC: TD3+BC (Fujimoto and Gu 2021) for every agent, with decentralised twin critics
``Q1_i, Q2_i(o_i, a_i)`` (OMAR's independent setting: no agent reads another's observation).

One :meth:`MATD3BCLearner.update` on a batch of transitions:

1. **Critics** (TD, every update). The next actions are the target actors' with smoothing
   noise, ``a'_i = clip(pi'_i(o'_i) + clip(N(0, policy_noise^2), -noise_clip, noise_clip), -1, 1)``;
   each agent's twins regress ``y_i = r_i + gamma (1 - terminated) min(Q1'_i, Q2'_i)(o'_i, a'_i)``.
2. **Actors** (every ``policy_delay`` updates, the first one included).
   ``L = -(alpha / mean|Q1|) Q1(o, pi(o)).mean() + MSE(pi(o), a)``, the mean ``|Q1|`` detached
   and taken over the batch and the agents, so alpha is scale-free.
3. **Targets**, after each actor step: the target actors and critics follow at rate ``tau``.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch
import torch.nn.functional as F

from mcgd_agent.base.learning import (
    Losses,
    frozen,
    normalised_q_loss,
    polyak_update,
    with_q_gap,
)
from mcgd_agent.base.noise import standard_normal
from mcgd_agent.baselines.config import MATD3BCConfig
from mcgd_agent.baselines.learner import ActorCriticLearner, td_critic_loss
from mcgd_agent.networks.normalization import ObservationNormalizer


def td3_bc_actor_loss(
    q_values: torch.Tensor, policy_actions: torch.Tensor, data_actions: torch.Tensor, alpha: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """TD3+BC's actor loss ``-(alpha / mean|Q|) Q.mean() + MSE(pi, a)``.

    Args:
        q_values: float ``(B, n)``, ``Q1_i(o_i, pi_i(o_i))``.
        policy_actions: float ``(B, n, d)``, ``pi(o)``.
        data_actions: float ``(B, n, d)``, the dataset's actions.
        alpha: the weight of the Q term.

    Returns:
        The loss and its MSE part (scalars); scaling ``q_values`` by ``c > 0`` changes neither.
    """
    action_loss = F.mse_loss(policy_actions, data_actions)
    q_term = normalised_q_loss(q_values.expand(2, *q_values.shape), first_head=True)
    return alpha * q_term + action_loss, action_loss


class MATD3BCLearner(ActorCriticLearner):
    """Actors, critics, their targets and optimisers (see :class:`BaselineLearner` for the
    args)."""

    config: MATD3BCConfig
    per_seed_state = ("actor_losses",)
    """What a stack of seeds keeps per seed besides its networks (the last actor step's
    losses, :mod:`mcgd_agent.base.seed_stack`)."""

    def build(self, normalizer: ObservationNormalizer) -> None:
        """The networks of :class:`ActorCriticLearner`; no actor step has run yet."""
        super().build(normalizer)
        self.actor_losses: Losses = {}

    def state_dict(self) -> dict:
        """The networks' state and the last actor step's losses (reported until the next)."""
        losses = {name: float(value) for name, value in self.actor_losses.items()}
        return super().state_dict() | {"actor_losses": losses}

    def load_state_dict(self, state: Mapping) -> None:
        """Restores what :meth:`state_dict` returned."""
        state = dict(state)
        losses = state.pop("actor_losses").items()
        self.actor_losses = {name: torch.tensor(float(value)) for name, value in losses}
        super().load_state_dict(state)

    def update(self, batch: Mapping[str, torch.Tensor]) -> Losses:
        """One critic step; every ``policy_delay`` updates an actor step and the target updates.

        Args:
            batch: as :meth:`BaselineLearner.update`.

        Returns:
            ``critic_loss``, ``q_mean`` (the critics' mean on the data), ``critic_grad_norm``,
            and the last actor step's ``actor_loss``, ``action_loss`` (its MSE part),
            ``q_term`` (its weighted Q part), ``q_policy`` (``Q1`` at ``pi(o)``),
            ``policy_grad_norm``; ``q_gap = q_policy - q_mean``.
        """
        config = self.config
        batch = self.own_batch(batch)
        losses, grad_norm = self.step(
            self.critic_optimizer, self.critics, 0.0, self._critic_loss, batch
        )
        losses["critic_grad_norm"] = grad_norm
        if self.updates % config.policy_delay == 0:
            self.actor_losses, grad_norm = self.step(
                self.actor_optimizer, self.actors, 0.0, self._actor_loss, batch
            )
            self.actor_losses["policy_grad_norm"] = grad_norm
            polyak_update(self.target_actors, self.actors, config.tau)
            polyak_update(self.target_critics, self.critics, config.tau)
        self.updates += 1
        return with_q_gap(losses | self.actor_losses)

    def _critic_loss(self, batch: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, Losses]:
        config = self.config
        with torch.no_grad():
            next_actions = self.target_actors(batch["next_observations"])
            noise = standard_normal(next_actions.shape, self.generator, self.device)
            noise = (noise * config.policy_noise).clamp(-config.noise_clip, config.noise_clip)
            next_actions = (next_actions + noise).clamp(-1.0, 1.0)
        inputs = self.critics.inputs(batch["observations"])
        loss, q_values = td_critic_loss(
            self.critics, self.target_critics, batch, inputs, next_actions, config.gamma
        )
        return loss, {"critic_loss": loss.detach(), "q_mean": q_values.mean().detach()}

    def _actor_loss(self, batch: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, Losses]:
        observations = batch["observations"]
        policy_actions = self.actors(observations)
        with frozen(self.critics):
            q_values = self.critics.first_head(self.critics.inputs(observations), policy_actions)
        loss, action_loss = td3_bc_actor_loss(
            q_values, policy_actions, batch["actions"], self.config.td3_bc_alpha
        )
        return loss, {
            "actor_loss": loss.detach(),
            "action_loss": action_loss.detach(),
            "q_term": (loss - action_loss).detach(),
            "q_policy": q_values.mean().detach(),
        }
