"""MA-BC: every agent's deterministic actor regressed on its own dataset actions.

One :meth:`BCLearner.update` on a batch: ``L = mean_i ||pi_i(o_i) - a_i||^2`` (the mean over
agents, transitions and action entries), one Adam step.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch
import torch.nn.functional as F

from mcgd_agent.base.learning import Losses, adam
from mcgd_agent.baselines.actor_policy import ActorPolicy
from mcgd_agent.baselines.learner import BaselineLearner
from mcgd_agent.baselines.networks import AgentActors
from mcgd_agent.networks.normalization import ObservationNormalizer


class BCLearner(BaselineLearner):
    """The actors of MA-BC and their optimiser (see :class:`BaselineLearner` for the args)."""

    batch_keys = ("observations", "actions")
    state_names = ("actors", "actor_optimizer")

    def build(self, normalizer: ObservationNormalizer) -> None:
        """The actors and their Adam optimiser."""
        task, config = self.task, self.config
        self.actors = AgentActors(
            task.num_agents, task.obs_dim, task.act_dim, config.actor_hidden_dim, normalizer
        )
        self.actor_optimizer = adam(self.actors.parameters(), config.actor_lr)

    def update(self, batch: Mapping[str, torch.Tensor]) -> Losses:
        """One regression step.

        Args:
            batch: float ``observations (B, n, obs_dim)`` and ``actions (B, n, d)``.

        Returns:
            ``action_loss``, the MSE before the step, and ``policy_grad_norm``.
        """
        inputs = self.own_batch(batch)
        losses, grad_norm = self.step(
            self.actor_optimizer, self.actors, 0.0, self._action_loss, inputs
        )
        self.updates += 1
        return losses | {"policy_grad_norm": grad_norm}

    def _action_loss(self, batch: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, Losses]:
        loss = F.mse_loss(self.actors(batch["observations"]), batch["actions"])
        return loss, {"action_loss": loss.detach()}

    def make_policy(self, seed: int) -> ActorPolicy:
        """The actors as a policy."""
        return ActorPolicy(self.task, self.actors, seed=seed)
