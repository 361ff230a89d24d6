"""The MATD3 learner: twin centralised critics per agent, target-policy smoothing, delayed
actor updates.

The actors are trained through the critics with every agent's action taken from the current
policies (the centralised policy gradient of FACMAC) rather than MADDPG's "other agents' actions
from the buffer": in these cooperative tasks the agents share (most of) their reward, and the
joint gradient coordinates them faster.
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from data_tools.behavior.config import MATD3Config
from data_tools.behavior.networks import Actors, TwinCritics, actor_inputs


class MATD3:
    """Networks, target networks and optimisers of one MATD3 run.

    Args:
        config: the run's hyper-parameters.
        num_agents, obs_dim, act_dim, state_dim: the task's sizes.
    """

    def __init__(
        self, config: MATD3Config, num_agents: int, obs_dim: int, act_dim: int, state_dim: int
    ):
        self.config = config
        actor_in = state_dim if config.centralised_actor else obs_dim
        self.actors = Actors(num_agents, actor_in, act_dim, config.hidden_dim)
        self.critics = TwinCritics(num_agents, state_dim, act_dim, config.hidden_dim)
        self.target_actors = copy.deepcopy(self.actors).requires_grad_(False)
        self.target_critics = copy.deepcopy(self.critics).requires_grad_(False)
        self.actor_optimizer = torch.optim.Adam(self.actors.parameters(), lr=config.actor_lr)
        self.critic_optimizer = torch.optim.Adam(self.critics.parameters(), lr=config.critic_lr)
        self.updates = 0

    def actor_inputs(self, observations: torch.Tensor, states: torch.Tensor) -> torch.Tensor:
        """What each actor reads (see :func:`actor_inputs`)."""
        return actor_inputs(observations, states, self.config.centralised_actor)

    @torch.no_grad()
    def act(self, observations: np.ndarray, states: np.ndarray) -> np.ndarray:
        """Deterministic actions ``(B, N, act_dim)`` for numpy ``observations`` and ``states``."""
        inputs = self.actor_inputs(
            torch.as_tensor(observations, dtype=torch.float32),
            torch.as_tensor(states, dtype=torch.float32),
        )
        return self.actors(inputs).numpy()

    def update(self, batch: dict[str, np.ndarray]) -> dict[str, float]:
        """One critic update, and every ``policy_delay``-th call an actor and target update."""
        cfg = self.config
        b = {name: torch.from_numpy(array) for name, array in batch.items()}
        with torch.no_grad():
            next_actions = self.target_actors(
                self.actor_inputs(b["next_observations"], b["next_states"])
            )
            smoothing = (torch.randn_like(next_actions) * cfg.policy_noise).clamp(
                -cfg.noise_clip, cfg.noise_clip
            )
            next_actions = (next_actions + smoothing).clamp(-1.0, 1.0)
            next_q = self.target_critics(b["next_states"], next_actions).min(dim=0).values
            target = b["rewards"] + cfg.gamma * (1.0 - b["terminations"]).unsqueeze(1) * next_q
        q = self.critics(b["states"], b["actions"])
        critic_loss = ((q - target.unsqueeze(0)) ** 2).mean()
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()
        self.updates += 1
        losses = {"critic_loss": critic_loss.item()}
        if self.updates % cfg.policy_delay == 0:
            actions = self.actors(self.actor_inputs(b["observations"], b["states"]))
            actor_loss = -self.critics(b["states"], actions)[0].mean()
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_optimizer.step()
            self._soft_update()
            losses["actor_loss"] = actor_loss.item()
        return losses

    @torch.no_grad()
    def _soft_update(self) -> None:
        for net, target in ((self.actors, self.target_actors), (self.critics, self.target_critics)):
            for param, target_param in zip(net.parameters(), target.parameters()):
                target_param.lerp_(param, self.config.tau)

    def state_dict(self) -> dict:
        """Everything needed to resume: networks, targets, optimisers, update count."""
        return {
            name: getattr(self, name).state_dict()
            for name in (
                "actors",
                "critics",
                "target_actors",
                "target_critics",
                "actor_optimizer",
                "critic_optimizer",
            )
        } | {"updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        """Restores what :meth:`state_dict` returned."""
        for name, value in state.items():
            if name == "updates":
                self.updates = int(value)
            else:
                getattr(self, name).load_state_dict(value)
