"""What the baseline learners share (the learner protocol of :mod:`mcgd_agent.training.algorithms`):
seeded construction, the update noise, the dataset check, the checkpointed state, the TD loss
of decentralised critics, and the actor-critic networks of MATD3+BC and OMAR.

A subclass builds its networks and optimisers (:meth:`BaselineLearner.build`), names the ones a
checkpoint holds (:attr:`BaselineLearner.state_names`), and writes ``update`` and
``make_policy``.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from mcgd_agent.base.device import Device, resolve_device
from mcgd_agent.base.learning import (
    Losses,
    SteppingLearner,
    adam,
    learner_state,
    load_learner_state,
)
from mcgd_agent.base.noise import RandomStream
from mcgd_agent.baselines.actor_policy import ActorPolicy
from mcgd_agent.baselines.networks import AgentActors, DecentralisedCritics
from mcgd_agent.networks.critics import td_target
from mcgd_agent.networks.normalization import ObservationNormalizer
from mcgd_envs.policies import EnvInfo

TRANSITION_KEYS = ("observations", "actions", "rewards", "next_observations", "terminations")
"""The dataset keys of a TD update."""

ACTION_BOUND_TOLERANCE = 1e-6


class BaselineLearner(SteppingLearner, ABC):
    """Networks, optimisers and the random stream of one baseline run.

    Args:
        config: the algorithm's hyper-parameters.
        task: agents and sizes.
        observation_mean, observation_std: float ``(obs_dim,)``, the dataset's statistics.
        seed: seeds the initialisation and the update noise (its own generator).
        device: where the networks, the batches and the noise live (see
            :func:`mcgd_agent.base.device.resolve_device`); the initialisation is drawn on the
            CPU either way.
    """

    batch_keys: tuple[str, ...] = TRANSITION_KEYS
    state_names: tuple[str, ...] = ()
    """The attributes (networks, their copies, optimisers) a checkpoint holds."""

    def __init__(
        self,
        config: Any,
        task: EnvInfo,
        observation_mean: torch.Tensor,
        observation_std: torch.Tensor,
        seed: int,
        device: Device = "cpu",
    ) -> None:
        self.device = resolve_device(device)
        self.config = config
        self.task = task
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.build(ObservationNormalizer(observation_mean, observation_std))
        for name in self.state_names:
            part = getattr(self, name)
            if isinstance(part, torch.nn.Module):
                part.to(self.device)
        self.generator: RandomStream = torch.Generator(device=self.device).manual_seed(seed)
        self.updates = 0

    @abstractmethod
    def build(self, normalizer: ObservationNormalizer) -> None:
        """Creates the networks (each reading ``normalizer``), their copies and optimisers, on
        the CPU (the networks of :attr:`state_names` then move to the device)."""

    @abstractmethod
    def update(self, batch: Mapping[str, torch.Tensor]) -> Losses:
        """One training step.

        Args:
            batch: float tensors of :attr:`batch_keys`: ``observations``,
                ``next_observations`` ``(B, n, obs_dim)``, ``actions`` ``(B, n, d)``,
                ``rewards`` ``(B, n)``, ``terminations`` ``(B,)``.

        Returns:
            The losses, by name.
        """

    @abstractmethod
    def make_policy(self, seed: int) -> Any:
        """The acting policy, sharing this learner's networks."""

    @classmethod
    def check_dataset(cls, config: Any, dataset: Any) -> None:
        """Refuses actions outside ``[-1, 1]``, the box the baselines' actors act in.

        Raises:
            ValueError: some action entry has ``|a| > 1``.
        """
        largest = float(np.abs(np.asarray(dataset.actions)).max())
        if largest > 1 + ACTION_BOUND_TOLERANCE:
            raise ValueError(
                f"'{dataset.path}' has actions up to |a| = {largest:.4g}, but the baselines act "
                "in the box [-1, 1]; rescale the dataset's actions into it."
            )

    def state_dict(self) -> dict:
        """Everything a resumed run needs: networks, copies, optimisers, noise stream."""
        return learner_state(self, self.state_names)

    def load_state_dict(self, state: Mapping) -> None:
        """Restores what :meth:`state_dict` returned."""
        load_learner_state(self, state)


def td_critic_loss(
    critics: DecentralisedCritics,
    target_critics: DecentralisedCritics,
    batch: Mapping[str, torch.Tensor],
    inputs: torch.Tensor,
    next_actions: torch.Tensor,
    gamma: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Both heads' TD loss towards ``y_i = r_i + gamma (1 - terminated) min(Q1'_i, Q2'_i)``.

    Args:
        critics, target_critics: the critics and their target copies.
        batch: as :meth:`BaselineLearner.update`.
        inputs: float ``(B, n, obs_dim)``, ``critics.inputs(batch["observations"])``.
        next_actions: float ``(B, n, d)``, the actions ``a'`` at the next observations.
        gamma: the discount.

    Returns:
        The loss (the sum over heads of the mean squared TD error) and the critics' values of
        the dataset's actions, float ``(2, B, n)``.
    """
    with torch.no_grad():
        next_inputs = target_critics.inputs(batch["next_observations"])
        next_q = target_critics.min_q(next_inputs, next_actions)
        target = td_target(batch["rewards"], batch["terminations"], next_q, gamma)
    q_values = critics(inputs, batch["actions"])
    return (q_values - target).square().mean(dim=(1, 2)).sum(), q_values


class ActorCriticLearner(BaselineLearner):
    """Deterministic actors, twin decentralised critics, target copies of both, Adam
    optimisers: the networks of MATD3+BC and OMAR (their configs name the sizes and rates)."""

    state_names = (
        "actors",
        "target_actors",
        "critics",
        "target_critics",
        "actor_optimizer",
        "critic_optimizer",
    )

    def build(self, normalizer: ObservationNormalizer) -> None:
        """Actors and critics, target copies, Adam optimisers."""
        task, config = self.task, self.config
        sizes = (task.num_agents, task.obs_dim, task.act_dim)
        self.actors = AgentActors(*sizes, config.actor_hidden_dim, normalizer)
        self.critics = DecentralisedCritics(*sizes, config.critic_hidden_dim, normalizer)
        self.target_actors = copy.deepcopy(self.actors).requires_grad_(False)
        self.target_critics = copy.deepcopy(self.critics).requires_grad_(False)
        self.actor_optimizer = adam(self.actors.parameters(), config.actor_lr)
        self.critic_optimizer = adam(self.critics.parameters(), config.critic_lr)

    def make_policy(self, seed: int) -> ActorPolicy:
        """The actors as a policy."""
        return ActorPolicy(self.task, self.actors, seed=seed)
