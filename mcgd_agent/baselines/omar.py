"""OMAR (Pan et al. 2022, ``ling-pan/OMAR``): per-agent conservative (CQL) critics, and actors
that imitate the best action a cross-entropy search finds on their own critic.

Agent ``i``'s actor and twin critics read its own observation (decentralised, as in OMAR). One
:meth:`OMARLearner.update` on a batch of transitions:

1. **Critics.** The TD loss of both heads, with the target actors' next actions
   ``a'_i = pi'_i(o'_i)`` and ``y_i = r_i + gamma (1 - terminated) min(Q1'_i, Q2'_i)(o'_i, a'_i)``,
   plus ``cql_alpha`` times the conservative penalty :func:`conservative_penalty` over
   ``cql_samples`` uniform random actions; with ``cql_policy_samples`` > 0 also over actions
   drawn around the actor's own (:func:`actions_around`), as CQL's importance-sampled
   :func:`importance_sampled_penalty` (OMAR's MaMuJoCo penalty).
2. **Actors.** :func:`cem_search` looks for ``argmax_a Q1_i(o_i, a)``: ``cem_iterations`` rounds of
   ``cem_samples`` Gaussian draws (mean 0, std ``cem_sigma`` at first, clipped to ``[-1, 1]``),
   the ``cem_elites`` best refitting the Gaussian and staying candidates. ``a_best`` is the better
   (by ``Q1_i``) of the search's action and ``pi_i(o_i)``, and
   ``L = w MSE(pi(o), a_best) - (1 - w) Q1(o, pi(o)).mean()`` with ``w = imitation_weight``.
3. **Targets.** The target actors and critics follow at rate ``tau``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import torch
import torch.nn.functional as F

from mcgd_agent.base.learning import Losses, frozen, polyak_update, with_q_gap
from mcgd_agent.base.noise import RandomStream, standard_normal, uniform
from mcgd_agent.base.seed_stack import per_seed
from mcgd_agent.baselines.config import OMARConfig
from mcgd_agent.baselines.learner import ActorCriticLearner, td_critic_loss
from mcgd_agent.baselines.networks import DecentralisedCritics

QFunction = Callable[[torch.Tensor], torch.Tensor]
"""Actions ``(S, B, n, d)`` -> values ``(S, B, n)`` at fixed observations."""


def conservative_penalty(data_q: torch.Tensor, sampled_q: torch.Tensor) -> torch.Tensor:
    """CQL's penalty ``logsumexp_a Q(o, a) - Q(o, a_data)`` per head, agent and transition.

    The soft maximum runs over the sampled actions and the dataset's action itself, so the
    penalty is at least 0, and it grows as the critic values the sampled actions above the
    data. (The uniform samples' log density, which OMAR subtracts, is the same for all of them
    and is left out, so the dataset's action weighs as one of them.)

    Args:
        data_q: float ``(2, B, n)``, both heads' values of the dataset's actions.
        sampled_q: float ``(2, S, B, n)``, their values of ``S`` sampled actions.

    Returns:
        float ``(2, B, n)``, each ``>= 0``.
    """
    candidates = torch.cat([data_q.unsqueeze(1), sampled_q], dim=1)
    return torch.logsumexp(candidates, dim=1) - data_q


def importance_sampled_penalty(
    data_q: torch.Tensor, sampled_q: torch.Tensor, log_density: torch.Tensor
) -> torch.Tensor:
    """CQL's penalty with its importance weights: ``logsumexp_s (Q(o, a_s) - log p(a_s)) -
    Q(o, a_data)`` per head, agent and transition, ``p`` the density each sample was drawn from
    (Kumar et al. 2020, as OMAR's MaMuJoCo code). Unlike :func:`conservative_penalty` it can be
    negative.

    Args:
        data_q: float ``(2, B, n)``, both heads' values of the dataset's actions.
        sampled_q: float ``(2, S, B, n)``, their values of ``S`` sampled actions.
        log_density: float ``(S, B, n)``, each sample's log density.

    Returns:
        float ``(2, B, n)``.
    """
    return torch.logsumexp(sampled_q - log_density, dim=1) - data_q


def actions_around(
    centres: torch.Tensor, samples: int, noise_std: float, generator: RandomStream = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """``samples`` actions per agent and transition around ``centres``: ``centres + N(0,
    noise_std^2)`` clipped to ``[-1, 1]``, and the log density of their noise (the clipping is
    not accounted for, as in OMAR and CQL).

    Args:
        centres: float ``(B, n, d)``.
        samples: ``S``.
        noise_std: the noise's std.
        generator: the noise's random stream.

    Returns:
        Actions float ``(S, B, n, d)`` in ``[-1, 1]`` and log densities float ``(S, B, n)``.
    """
    noise = noise_std * standard_normal((samples, *centres.shape), generator, centres.device)
    log_density = torch.distributions.Normal(0.0, noise_std).log_prob(noise).sum(dim=-1)
    return (centres + noise).clamp(-1.0, 1.0), log_density


def sampled_values(
    critics: DecentralisedCritics, inputs: torch.Tensor, actions: torch.Tensor
) -> torch.Tensor:
    """Both heads' values of ``S`` action samples at the same observations.

    Args:
        critics: the critics.
        inputs: float ``(B, n, f)`` from ``critics.inputs``.
        actions: float ``(S, B, n, d)``.

    Returns:
        float ``(2, S, B, n)``.
    """
    return critics(inputs.expand(actions.shape[0], *inputs.shape), actions)


def cem_search(
    q_function: QFunction,
    shape: tuple[int, int, int],
    config: OMARConfig,
    generator: RandomStream = None,
    device: torch.device | str | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The best action a cross-entropy search finds for every agent and transition.

    Every iteration draws ``cem_samples`` actions per agent from the current Gaussian (clipped to
    ``[-1, 1]``), keeps the ``cem_elites`` best of them and of the previous elites, and refits
    the Gaussian's mean and std to those elites. The previous elites stay candidates, so the
    result is at least as good as the best of every round's draws.

    Args:
        q_function: actions ``(S, B, n, d)`` -> values ``(S, B, n)``.
        shape: ``(B, n, d)``.
        config: the search's settings (``cem_*``).
        generator: the draws' random stream.
        device: where the search runs (default the CPU).

    Returns:
        The best actions float ``(B, n, d)`` and their values ``(B, n)``.
    """
    mean = torch.zeros(shape, device=device)
    std = torch.full(shape, config.cem_sigma, device=device)
    elites = elite_values = None
    for _ in range(config.cem_iterations):
        noise = standard_normal((config.cem_samples, *shape), generator, device)
        candidates = (mean + std * noise).clamp(-1.0, 1.0)
        values = q_function(candidates)
        if elites is not None:
            candidates = torch.cat([candidates, elites])
            values = torch.cat([values, elite_values])
        elite_values, order = values.topk(config.cem_elites, dim=0)
        elites = candidates.gather(0, order.unsqueeze(-1).expand(-1, *shape))
        mean, std = elites.mean(dim=0), elites.std(dim=0)
    return elites[0], elite_values[0]


class OMARLearner(ActorCriticLearner):
    """Actors, CQL critics, their targets and optimisers (see :class:`BaselineLearner` for the
    args)."""

    config: OMARConfig

    def update(self, batch: Mapping[str, torch.Tensor]) -> Losses:
        """One critic step, one actor step, then the target updates.

        Args:
            batch: as :meth:`BaselineLearner.update`.

        Returns:
            ``critic_loss`` (TD plus penalty), ``cql_penalty``, ``q_mean`` (the critics' mean on
            the data), ``critic_grad_norm``, ``actor_loss``, ``imitation_loss`` (its MSE to
            ``a_best``), ``imitation_term`` and ``q_term`` (its two weighted parts), ``q_policy``
            (``Q1`` at ``pi(o)``), ``policy_grad_norm`` and ``q_gap = q_policy - q_mean``.
        """
        config = self.config
        batch = self.own_batch(batch)
        inputs = per_seed(self.seed_stack, self.critics.inputs, batch["observations"])
        losses, grad_norm = self.step(
            self.critic_optimizer, self.critics, config.grad_clip, self._critic_loss, batch, inputs
        )
        losses["critic_grad_norm"] = grad_norm
        actor_losses, grad_norm = self.step(
            self.actor_optimizer,
            self.actors,
            config.grad_clip,
            self._actor_loss,
            batch["observations"],
            inputs,
        )
        losses |= actor_losses | {"policy_grad_norm": grad_norm}
        polyak_update(self.target_actors, self.actors, self.config.tau)
        polyak_update(self.target_critics, self.critics, self.config.tau)
        self.updates += 1
        return with_q_gap(losses)

    def _critic_loss(
        self, batch: Mapping[str, torch.Tensor], inputs: torch.Tensor
    ) -> tuple[torch.Tensor, Losses]:
        config, actions = self.config, batch["actions"]
        with torch.no_grad():
            next_actions = self.target_actors(batch["next_observations"])
        td_loss, q_values = td_critic_loss(
            self.critics, self.target_critics, batch, inputs, next_actions, config.gamma
        )
        draw = uniform((config.cql_samples, *actions.shape), self.generator, self.device)
        uniform_actions = 2 * draw - 1
        if config.cql_policy_samples == 0:
            sampled_q = sampled_values(self.critics, inputs, uniform_actions)
            penalty = conservative_penalty(q_values, sampled_q)
        else:
            penalty = self._importance_sampled_penalty(batch, inputs, q_values, uniform_actions)
        penalty = penalty.mean(dim=(1, 2)).sum()
        loss = td_loss + config.cql_alpha * penalty
        return loss, {
            "critic_loss": loss.detach(),
            "cql_penalty": penalty.detach(),
            "q_mean": q_values.mean().detach(),
        }

    def _importance_sampled_penalty(
        self,
        batch: Mapping[str, torch.Tensor],
        inputs: torch.Tensor,
        data_q: torch.Tensor,
        uniform_actions: torch.Tensor,
    ) -> torch.Tensor:
        """:func:`importance_sampled_penalty` ``(2, B, n)`` over ``uniform_actions (S, B, n, d)``
        and ``cql_policy_samples`` actions around the actors' at ``o`` and at ``o'`` each, all
        scored at ``o``."""
        config = self.config
        with torch.no_grad():
            centres = [self.actors(batch["observations"]), self.actors(batch["next_observations"])]
        draws = [
            actions_around(c, config.cql_policy_samples, config.cql_policy_noise, self.generator)
            for c in centres
        ]
        uniform_log_density = uniform_actions.new_full(
            uniform_actions.shape[:-1], -uniform_actions.shape[-1] * math.log(2.0)
        )
        actions = torch.cat([uniform_actions, *(sampled for sampled, _ in draws)])
        log_density = torch.cat([uniform_log_density, *(density for _, density in draws)])
        sampled_q = sampled_values(self.critics, inputs, actions)
        return importance_sampled_penalty(data_q, sampled_q, log_density)

    def _actor_loss(
        self, observations: torch.Tensor, inputs: torch.Tensor
    ) -> tuple[torch.Tensor, Losses]:
        config = self.config
        policy_actions = self.actors(observations)
        with frozen(self.critics):
            policy_q = self.critics.first_head(inputs, policy_actions)
            with torch.no_grad():
                searched, searched_q = cem_search(
                    lambda candidates: self.critics.first_head(
                        inputs.expand(len(candidates), *inputs.shape), candidates
                    ),
                    tuple(policy_actions.shape),
                    config,
                    self.generator,
                    self.device,
                )
        policy_better = (policy_q.detach() >= searched_q).unsqueeze(-1)
        best_actions = torch.where(policy_better, policy_actions.detach(), searched)
        imitation_loss = F.mse_loss(policy_actions, best_actions)
        weight = config.imitation_weight
        imitation_term = weight * imitation_loss
        policy_value = policy_q.mean()
        q_term = -(1 - weight) * policy_value
        loss = imitation_term + q_term
        return loss, {
            "actor_loss": loss.detach(),
            "imitation_loss": imitation_loss.detach(),
            "imitation_term": imitation_term.detach(),
            "q_term": q_term.detach(),
            "q_policy": policy_value.detach(),
        }
