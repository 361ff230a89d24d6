"""The MCGD training step (paper Algorithm 2, with Diffusion-QL's critic and Q term).

One :meth:`MCGDLearner.update` on a batch of transitions:

1. **Critics** (TD). Each agent's twin critics regress
   ``y_i = s r_i + gamma (1 - terminated) min(Q1'_i, Q2'_i)(o_bar'_i, a'_i)``, where the next
   joint action ``a'`` is sampled by the EMA denoiser at the next observations
   (:func:`mcgd_agent.mcgd.sampler.sample_actions`) with ``target_sampling_steps`` strided reverse
   steps, one shared chain per transition and ``target_num_candidates`` start candidates (a
   full chain with scored candidates would cost ~10x more; docs/agent.md measures the choice).
2. **Denoiser**. The k-NN graph of the observations is noised at one random step
   ``k ~ U{1..K}`` per graph: slots by :class:`EdgeDiffusion`, actions by :class:`NodeDiffusion`
   with ``Sigma_i`` from the clean neighbourhood's actions. The denoiser predicts
   ``(E_hat, A_hat)`` and minimises
   ``L_ce(E_hat, E_0) + ||A - A_hat||^2 + lambda * q_loss(A_hat)`` with
   ``q_loss = -Q1(o_bar, A_hat).mean() / |Q2(o_bar, A_hat)|.mean().detach()`` (heads swapped
   with probability 1/2, as Diffusion-QL does).
3. **Averages**. The EMA denoiser follows with decay ``ema_decay`` (a copy for the first
   ``ema_start`` updates) and the target critics with rate ``tau``.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from mcgd_agent.base.device import Device, resolve_device
from mcgd_agent.base.learning import (
    Losses,
    SteppingLearner,
    adam,
    critics_q_term,
    learner_state,
    load_learner_state,
    polyak_update,
    with_q_gap,
)
from mcgd_agent.base.noise import RandomStream, integers
from mcgd_agent.base.seed_stack import per_seed
from mcgd_agent.diffusion.edge_diffusion import edge_cross_entropy
from mcgd_agent.diffusion.graph import CoordinationGraph
from mcgd_agent.diffusion.value_checks import trusted_values
from mcgd_agent.mcgd.config import MCGDConfig
from mcgd_agent.mcgd.policy import MCGDPolicy, build_networks
from mcgd_agent.mcgd.processes import GraphDiffusion, slot_adjacency
from mcgd_agent.mcgd.sampler import sample_actions
from mcgd_agent.networks.critics import td_target
from mcgd_agent.networks.normalization import ObservationNormalizer
from mcgd_envs.policies import EnvInfo

GraphTensors = tuple[tuple[torch.Tensor, ...], torch.Tensor]
"""A batch's coordination graph as tensors (:class:`CoordinationGraph`'s fields, in order)
and the critics' inputs on it, float ``(B, n, f)``."""

BATCH_KEYS = ("observations", "actions", "rewards", "next_observations", "terminations")
"""The dataset keys an update reads."""


class MCGDLearner(SteppingLearner):
    """Networks, averaged copies, optimisers and the random stream of one MCGD run.

    Args:
        config: the agent's hyper-parameters.
        task: agents and sizes.
        observation_mean, observation_std: float ``(obs_dim,)``, the dataset's statistics.
        seed: seeds the initialisation and the diffusion noise (its own generator).
        device: where the networks, the batches and the noise live (see
            :func:`mcgd_agent.base.device.resolve_device`); the initialisation is drawn on the
            CPU either way, so a seed starts from the same weights on every device.
    """

    batch_keys = BATCH_KEYS
    state_names = (
        "denoiser",
        "ema_denoiser",
        "critics",
        "target_critics",
        "denoiser_optimizer",
        "critic_optimizer",
    )
    """The attributes (networks, their copies, optimisers) a checkpoint holds."""

    def __init__(
        self,
        config: MCGDConfig,
        task: EnvInfo,
        observation_mean: torch.Tensor,
        observation_std: torch.Tensor,
        seed: int,
        device: Device = "cpu",
    ) -> None:
        self.device = resolve_device(device)
        self.config = config
        self.task = task
        self.processes = GraphDiffusion.from_config(config)
        normalizer = ObservationNormalizer(observation_mean, observation_std)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            denoiser, critics = build_networks(config, task, normalizer)
        self.denoiser, self.critics = denoiser.to(self.device), critics.to(self.device)
        self.ema_denoiser = copy.deepcopy(self.denoiser).requires_grad_(False)
        self.target_critics = copy.deepcopy(self.critics).requires_grad_(False)
        self.denoiser_optimizer = adam(self.denoiser.parameters(), config.denoiser_lr)
        self.critic_optimizer = adam(self.critics.parameters(), config.critic_lr)
        self.generator: RandomStream = torch.Generator(device=self.device).manual_seed(seed)
        self.target_settings = config.target_sampler_settings()
        self.updates = 0

    @classmethod
    def check_dataset(cls, config: MCGDConfig, dataset: Any) -> None:
        """Refuses data MCGD cannot learn from.

        Raises:
            ValueError: fewer than 2 agents (no coordination graph), or ``discrete_actions``
                with actions that are not one-hot vectors.
        """
        if dataset.num_agents < 2:
            raise ValueError(
                f"'{dataset.path}' has {dataset.num_agents} agent; MCGD's coordination graph "
                "needs at least 2."
            )
        if config.discrete_actions:
            actions = np.asarray(dataset.actions)
            if not (np.isin(actions, (0.0, 1.0)).all() and (actions.sum(-1) == 1).all()):
                raise ValueError(
                    f"'{dataset.path}' has actions that are not one-hot vectors; "
                    "discrete_actions needs one-hot actions (or train without it)."
                )

    def update(self, batch: Mapping[str, torch.Tensor]) -> Losses:
        """One critic step, one denoiser step, then the EMA and target updates.

        Args:
            batch: float tensors ``observations``, ``next_observations`` ``(B, n, obs_dim)``,
                ``actions`` ``(B, n, d)``, ``rewards`` ``(B, n)``, ``terminations`` ``(B,)``.

        Returns:
            ``critic_loss``, ``edge_loss`` (``L_ce``; 0 without edge diffusion),
            ``action_loss`` (the MSE), ``q_loss``, ``q_term`` (``q_weight * q_loss``),
            ``q_mean`` and ``q_policy`` (the critics' mean on the data's and on the predicted
            actions), ``q_gap = q_policy - q_mean``, ``critic_grad_norm`` and
            ``policy_grad_norm`` (before clipping).
        """
        config = self.config
        batch = self.own_batch(batch)
        with trusted_values():  # the batch is the validated dataset's: no value read back
            graph = per_seed(self.seed_stack, self._graph, batch["observations"])
            losses, critic_grad_norm = self.step(
                self.critic_optimizer,
                self.critics,
                config.grad_clip,
                self._critic_loss,
                batch,
                graph,
            )
            denoiser_losses, denoiser_grad_norm = self.step(
                self.denoiser_optimizer,
                self.denoiser,
                config.grad_clip,
                self._denoiser_loss,
                batch,
                graph,
            )
        losses |= denoiser_losses
        losses |= {"critic_grad_norm": critic_grad_norm, "policy_grad_norm": denoiser_grad_norm}
        ema_rate = 1.0 if self.updates < self.config.ema_start else 1.0 - self.config.ema_decay
        polyak_update(self.ema_denoiser, self.denoiser, ema_rate)
        polyak_update(self.target_critics, self.critics, self.config.tau)
        self.updates += 1
        return with_q_gap(losses)

    def _graph(self, observations: torch.Tensor) -> GraphTensors:
        """The coordination graph of ``observations (B, n, obs_dim)`` (its fields, in order)
        and the critics' inputs on it."""
        graph = self.processes.coordination_graph(observations)
        fields = tuple(getattr(graph, field.name) for field in dataclasses.fields(graph))
        return fields, self.critics.inputs(observations, graph.neighbours)

    def _critic_loss(
        self, batch: Mapping[str, torch.Tensor], graph: GraphTensors
    ) -> tuple[torch.Tensor, Losses]:
        config, (_, critic_inputs) = self.config, graph
        with torch.no_grad():
            next_observations = batch["next_observations"]
            next_actions = sample_actions(
                self.ema_denoiser,
                self.critics,
                self.processes,
                next_observations,
                self.target_settings,
                self.generator,
                config.discrete_actions,
            )
            next_neighbours = self.processes.coordination_graph(next_observations).neighbours
            next_inputs = self.target_critics.inputs(next_observations, next_neighbours)
            next_q = self.target_critics.min_q(next_inputs, next_actions)
            rewards = config.reward_scale * batch["rewards"]
            target = td_target(rewards, batch["terminations"], next_q, config.gamma)
        q_values = self.critics(critic_inputs, batch["actions"])
        loss = (q_values - target).square().mean(dim=(1, 2)).sum()
        return loss, {"critic_loss": loss.detach(), "q_mean": q_values.mean().detach()}

    def _denoiser_loss(
        self, batch: Mapping[str, torch.Tensor], graph: GraphTensors
    ) -> tuple[torch.Tensor, Losses]:
        config, processes, actions = self.config, self.processes, batch["actions"]
        fields, critic_inputs = graph
        graph = CoordinationGraph(*fields)
        batch_size = actions.shape[0]
        steps = integers(
            1, processes.schedule.num_steps + 1, (batch_size,), self.generator, self.device
        )
        if processes.edge_diffusion:
            noisy_slots = processes.edges(graph).q_sample(graph.neighbours, steps, self.generator)
            adjacency = slot_adjacency(noisy_slots)
        else:
            adjacency = graph.symmetric_adjacency
        noise_factor = processes.nodes.noise_factor(actions, graph.neighbours)
        noisy_actions = processes.nodes.q_sample(actions, steps, noise_factor, self.generator)
        encoding = self.denoiser.encode(batch["observations"])
        step_features = self.denoiser.embed_steps(steps)
        edge_logits, predicted = self.denoiser(noisy_actions, adjacency, encoding, step_features)
        edge_loss = (
            edge_cross_entropy(edge_logits, graph.adjacency)
            if processes.edge_diffusion
            else predicted.new_zeros(())
        )
        action_loss = F.mse_loss(predicted, actions)
        q_loss, q_policy = critics_q_term(
            self.critics, critic_inputs.detach(), predicted, self.generator
        )
        q_term = config.q_weight * q_loss
        loss = edge_loss + action_loss + q_term
        return loss, {
            "edge_loss": edge_loss.detach(),
            "action_loss": action_loss.detach(),
            "q_loss": q_loss.detach(),
            "q_term": q_term.detach(),
            "q_policy": q_policy,
        }

    def make_policy(self, seed: int):
        """The acting policy (EMA denoiser, critics), sharing this learner's networks."""
        return MCGDPolicy(self.config, self.task, self.ema_denoiser, self.critics, seed=seed)

    def state_dict(self) -> dict:
        """Everything a resumed run needs: networks, averages, optimisers, noise stream."""
        return learner_state(self, self.state_names)

    def load_state_dict(self, state: Mapping) -> None:
        """Restores what :meth:`state_dict` returned."""
        load_learner_state(self, state)
