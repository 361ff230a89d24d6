"""Deterministic per-agent actors as a policy: the acting half of MA-BC, MATD3+BC and OMAR.

>>> policy = ActorPolicy.load("runs/spread-bc", seed=0)  # doctest: +SKIP
>>> actions = policy.act(observations)  # (B, N, obs_dim) -> (B, N, act_dim)  # doctest: +SKIP

Agent ``i`` acts on its own observation ``o_i`` only; ``reset`` keeps the seed but changes
nothing else (the actors draw no noise).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch

from mcgd_agent.base.device import module_device
from mcgd_agent.base.joint_policy import JointPolicy
from mcgd_agent.baselines.config import BCConfig, MATD3BCConfig, OMARConfig
from mcgd_agent.baselines.networks import AgentActors
from mcgd_envs.policies import EnvInfo

ACTOR_ALGORITHMS = {"bc": BCConfig, "matd3bc": MATD3BCConfig, "omar": OMARConfig}
"""The algorithms whose checkpoints hold ``actors`` and an ``actor_hidden_dim``, with their
config classes."""


class ActorPolicy(JointPolicy):
    """``a_i = pi_i(o_i)`` for every agent.

    Args:
        task: agents and sizes.
        actors: the trained actors.
        seed: kept for :meth:`reset` (the actors are deterministic).

    The policy acts on the device of ``actors``.
    """

    RUN_CONFIGS = ACTOR_ALGORITHMS

    def __init__(self, task: EnvInfo, actors: AgentActors, seed: int = 0) -> None:
        super().__init__(task, seed, device=module_device(actors))
        self.actors = actors

    @classmethod
    def from_run(
        cls, config: Any, task: EnvInfo, state: Mapping[str, Any], device: torch.device, seed: int
    ) -> ActorPolicy:
        """The run's ``actors`` (see :meth:`JointPolicy.from_run`)."""
        actors = AgentActors(task.num_agents, task.obs_dim, task.act_dim, config.actor_hidden_dim)
        actors.load_state_dict(state["actors"])
        return cls(task, actors.requires_grad_(False).to(device), seed=seed)

    def joint_actions(self, observations: torch.Tensor) -> torch.Tensor:
        """``pi_i(o_i)``: ``(B, N, obs_dim) -> (B, N, act_dim)``."""
        return self.actors(observations)
