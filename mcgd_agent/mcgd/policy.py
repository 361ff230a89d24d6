"""A trained MCGD agent as a policy: ``MCGDPolicy.load(run_dir, seed)`` then ``act``.

>>> policy = MCGDPolicy.load("runs/spread", seed=0)  # doctest: +SKIP
>>> actions = policy.act_batch(observations)  # (B, N, obs_dim) -> (B, N, act_dim)  # doctest: +SKIP
>>> policy.act({"agent_0": o0, "agent_1": o1, "agent_2": o2})  # one environment  # doctest: +SKIP

``MCGDPolicy.load(run_dir, seed, device="cuda")`` acts on a GPU (the arrays in and out stay NumPy).

Execution reads every agent's observation: the coordination graph, the neighbourhood means of the
critics and the denoiser's attention all need the neighbours' observations (see docs/agent.md).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import torch

from mcgd_agent.base.device import module_device
from mcgd_agent.base.joint_policy import JointPolicy
from mcgd_agent.mcgd.config import MCGDConfig
from mcgd_agent.mcgd.processes import GraphDiffusion
from mcgd_agent.mcgd.sampler import sample_actions
from mcgd_agent.networks.critics import AgentCritics
from mcgd_agent.networks.denoiser import GraphDenoiser
from mcgd_agent.networks.normalization import ObservationNormalizer
from mcgd_envs.policies import EnvInfo


def build_networks(
    config: MCGDConfig, task: EnvInfo, normalizer: ObservationNormalizer
) -> tuple[GraphDenoiser, AgentCritics]:
    """The denoiser and the critics of ``config`` for ``task``, both reading ``normalizer``."""
    denoiser = GraphDenoiser(
        num_agents=task.num_agents,
        obs_dim=task.obs_dim,
        act_dim=task.act_dim,
        hidden_dim=config.hidden_dim,
        num_layers=config.num_layers,
        num_heads=config.num_heads,
        agent_ids=config.agent_ids,
        bounded_actions=not config.discrete_actions,
        normalizer=copy.deepcopy(normalizer),
        detached_edge_head=config.detached_edge_head,
    )
    critics = AgentCritics(
        num_agents=task.num_agents,
        obs_dim=task.obs_dim,
        act_dim=task.act_dim,
        hidden_dim=config.critic_hidden_dim,
        own_observation=config.critic_own_observation,
        normalizer=copy.deepcopy(normalizer),
    )
    return denoiser, critics


class MCGDPolicy(JointPolicy):
    """Joint actions from the EMA denoiser and the critics (Algorithm 1).

    Args:
        config: the agent's config (processes and sampler settings).
        task: agents and sizes.
        denoiser: the acting (EMA) denoiser.
        critics: the critics that score the candidate actions.
        seed: the sampler's random stream starts here; :meth:`reset` returns to it.

    The policy acts on the device of ``denoiser``.
    """

    RUN_CONFIGS = {"mcgd": MCGDConfig}

    def __init__(
        self,
        config: MCGDConfig,
        task: EnvInfo,
        denoiser: GraphDenoiser,
        critics: AgentCritics,
        seed: int = 0,
    ) -> None:
        self.config = config
        self.denoiser = denoiser
        self.critics = critics
        self.processes = GraphDiffusion.from_config(config)
        self.settings = config.sampler_settings()
        super().__init__(task, seed, device=module_device(denoiser))

    @classmethod
    def from_run(
        cls,
        config: MCGDConfig,
        task: EnvInfo,
        state: Mapping[str, Any],
        device: torch.device,
        seed: int,
    ) -> MCGDPolicy:
        """The run's EMA denoiser and critics (see :meth:`JointPolicy.from_run`)."""
        normalizer = ObservationNormalizer.identity(task.obs_dim)
        denoiser, critics = build_networks(config, task, normalizer)
        denoiser.load_state_dict(state["ema_denoiser"])
        critics.load_state_dict(state["critics"])
        denoiser.requires_grad_(False).to(device)
        critics.requires_grad_(False).to(device)
        return cls(config, task, denoiser, critics, seed=seed)

    def joint_actions(self, observations: torch.Tensor) -> torch.Tensor:
        """Algorithm 1 for ``observations`` float ``(B, N, obs_dim)``: float ``(B, N, act_dim)``
        in ``[-1, 1]`` (one-hot for discrete actions)."""
        return sample_actions(
            self.denoiser,
            self.critics,
            self.processes,
            observations,
            self.settings,
            self.generator,
            self.config.discrete_actions,
        )
