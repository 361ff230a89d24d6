"""Independent Diffusion-QL (Wang et al. 2023, ``Zhendong-Wang/Diffusion-Policies-for-Offline-RL``
``agents/ql_diffusion.py``) for every agent: MCGD without its coordination graph.

Agent ``i``'s policy is a DDPM over its action given its own observation, its twin critics read
``(o_i, a_i)`` (:mod:`mcgd_agent.baselines.diffusion_policy`). The denoisers predict the
noise of the noisy action (Diffusion-QL's ``predict_epsilon``; ``prediction = "clean"``: the clean
action, as MCGD's does). One :meth:`DiffusionQLLearner.update` on a batch of transitions:

1. **Critics** (TD). The next actions ``a'`` are a full reverse chain of the EMA denoisers at the
   next observations; ``y_i = r_i + gamma (1 - terminated) min(Q1'_i, Q2'_i)(o'_i, a'_i)``.
2. **Denoisers.** One step ``k ~ U{1..K}`` per transition noises the actions,
   ``a_k = sqrt(alpha_bar_k) a + sqrt(1 - alpha_bar_k) z``, and
   ``L = MSE(f(a_k, k, o), z) + q_weight * q_loss(a_hat)`` (``MSE(f, a)`` when the denoisers
   predict the clean action), where ``a_hat`` is a full reverse
   chain of the denoisers at ``o`` (gradients through every step) and
   ``q_loss = -Q1(o, a_hat).mean() / |Q2(o, a_hat)|.mean().detach()``, heads swapped with
   probability 1/2.
3. **Averages.** The EMA denoisers follow with decay ``ema_decay`` every ``ema_every`` updates
   (a copy for the first ``ema_start`` updates), the target critics with rate ``tau``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping

import torch
import torch.nn.functional as F

from mcgd_agent.base.learning import (
    Losses,
    adam,
    critics_q_term,
    polyak_update,
    with_q_gap,
)
from mcgd_agent.base.noise import integers, standard_normal
from mcgd_agent.base.seed_stack import per_seed
from mcgd_agent.baselines.config import DiffusionQLConfig
from mcgd_agent.baselines.diffusion_policy import (
    DiffusionQLPolicy,
    action_diffusion,
    build_networks,
    isotropic_factor,
    reverse_chain,
)
from mcgd_agent.baselines.learner import BaselineLearner, td_critic_loss
from mcgd_agent.diffusion.value_checks import trusted_values
from mcgd_agent.networks.normalization import ObservationNormalizer


class DiffusionQLLearner(BaselineLearner):
    """Denoisers, critics, their averaged copies and optimisers (see :class:`BaselineLearner`
    for the args)."""

    config: DiffusionQLConfig
    state_names = (
        "denoisers",
        "ema_denoisers",
        "critics",
        "target_critics",
        "denoiser_optimizer",
        "critic_optimizer",
    )

    def build(self, normalizer: ObservationNormalizer) -> None:
        """Denoisers and critics, EMA and target copies, Adam optimisers, the noise process."""
        config = self.config
        self.nodes = action_diffusion(config)
        self.denoisers, self.critics = build_networks(config, self.task, normalizer)
        self.ema_denoisers = copy.deepcopy(self.denoisers).requires_grad_(False)
        self.target_critics = copy.deepcopy(self.critics).requires_grad_(False)
        self.denoiser_optimizer = adam(self.denoisers.parameters(), config.denoiser_lr)
        self.critic_optimizer = adam(self.critics.parameters(), config.critic_lr)

    def update(self, batch: Mapping[str, torch.Tensor]) -> Losses:
        """One critic step, one denoiser step, then the EMA and target updates.

        Args:
            batch: as :meth:`BaselineLearner.update`.

        Returns:
            ``critic_loss``, ``q_mean`` (the critics' mean on the data), ``critic_grad_norm``,
            ``action_loss`` (the denoising MSE), ``q_loss``, ``q_term`` (``q_weight * q_loss``),
            ``q_policy`` (the critics' mean on the chain's actions), ``policy_grad_norm`` and
            ``q_gap = q_policy - q_mean``.
        """
        config = self.config
        batch = self.own_batch(batch)
        inputs = per_seed(self.seed_stack, self.critics.inputs, batch["observations"])
        with trusted_values():  # steps the learner drew itself: no value read back
            losses, grad_norm = self.step(
                self.critic_optimizer,
                self.critics,
                config.grad_clip,
                self._critic_loss,
                batch,
                inputs,
            )
            denoiser_losses, denoiser_grad_norm = self.step(
                self.denoiser_optimizer,
                self.denoisers,
                config.grad_clip,
                self._denoiser_loss,
                batch,
                inputs,
            )
        losses |= denoiser_losses
        losses |= {"critic_grad_norm": grad_norm, "policy_grad_norm": denoiser_grad_norm}
        if self.updates < config.ema_start:
            polyak_update(self.ema_denoisers, self.denoisers, 1.0)
        elif self.updates % config.ema_every == 0:
            polyak_update(self.ema_denoisers, self.denoisers, 1.0 - config.ema_decay)
        polyak_update(self.target_critics, self.critics, config.tau)
        self.updates += 1
        return with_q_gap(losses)

    def _critic_loss(
        self, batch: Mapping[str, torch.Tensor], inputs: torch.Tensor
    ) -> tuple[torch.Tensor, Losses]:
        config = self.config
        with torch.no_grad():
            next_actions = reverse_chain(
                self.ema_denoisers, self.nodes, batch["next_observations"], self.generator
            )
        loss, q_values = td_critic_loss(
            self.critics, self.target_critics, batch, inputs, next_actions, config.gamma
        )
        return loss, {"critic_loss": loss.detach(), "q_mean": q_values.mean().detach()}

    def _denoiser_loss(
        self, batch: Mapping[str, torch.Tensor], inputs: torch.Tensor
    ) -> tuple[torch.Tensor, Losses]:
        config, nodes = self.config, self.nodes
        observations, actions = batch["observations"], batch["actions"]
        steps = integers(
            1, nodes.schedule.num_steps + 1, (actions.shape[0],), self.generator, self.device
        )
        noise = standard_normal(actions.shape, self.generator, self.device)
        noisy_actions = nodes.add_noise(actions, noise, steps, isotropic_factor(actions))
        target = noise if self.denoisers.predicts_noise else actions
        action_loss = F.mse_loss(self.denoisers(noisy_actions, steps, observations), target)
        sampled = reverse_chain(self.denoisers, nodes, observations, self.generator)
        q_loss, q_policy = critics_q_term(self.critics, inputs, sampled, self.generator)
        q_term = config.q_weight * q_loss
        loss = action_loss + q_term
        return loss, {
            "action_loss": action_loss.detach(),
            "q_loss": q_loss.detach(),
            "q_term": q_term.detach(),
            "q_policy": q_policy,
        }

    def make_policy(self, seed: int) -> DiffusionQLPolicy:
        """The acting policy (EMA denoisers, target critics), sharing this learner's networks."""
        return DiffusionQLPolicy(
            self.config, self.task, self.ema_denoisers, self.target_critics, seed=seed
        )
