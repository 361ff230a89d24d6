"""Independent per-agent diffusion policies (the acting half of Diffusion-QL): the networks, the
reverse chain, and a checkpoint as a policy.

Agent ``i``'s action is a DDPM sample given its own observation ``o_i``: MCGD's node diffusion
with ``Sigma_i = I`` (:class:`mcgd_agent.diffusion.node_diffusion.NodeDiffusion`,
``isotropic=True``) on MCGD's noise schedule, no coordination graph. When acting, each agent draws
``action_samples`` actions and executes one drawn with probability ``softmax(Q)`` of its target
critics (Diffusion-QL's ``sample_action``).

>>> policy = DiffusionQLPolicy.load("runs/spread-dql", seed=0)  # doctest: +SKIP
>>> actions = policy.act(observations)  # (B, N, obs_dim) -> (B, N, act_dim)  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch

from mcgd_agent.base.device import module_device
from mcgd_agent.base.joint_policy import JointPolicy
from mcgd_agent.base.noise import RandomStream, standard_normal
from mcgd_agent.baselines.config import DiffusionQLConfig
from mcgd_agent.baselines.networks import AgentDenoisers, DecentralisedCritics
from mcgd_agent.diffusion.node_diffusion import NodeDiffusion
from mcgd_agent.diffusion.schedule import NoiseSchedule
from mcgd_agent.networks.normalization import ObservationNormalizer
from mcgd_envs.policies import EnvInfo


def build_networks(
    config: DiffusionQLConfig, task: EnvInfo, normalizer: ObservationNormalizer
) -> tuple[AgentDenoisers, DecentralisedCritics]:
    """The denoisers and the critics of ``config`` for ``task``, both reading ``normalizer``."""
    sizes = (task.num_agents, task.obs_dim, task.act_dim)
    shape = {"hidden_layers": config.hidden_layers, "activation": config.activation}
    denoisers = AgentDenoisers(
        *sizes,
        config.denoiser_hidden_dim,
        normalizer,
        predicts_noise=config.prediction == "noise",
        **shape,
    )
    critics = DecentralisedCritics(*sizes, config.critic_hidden_dim, normalizer, **shape)
    return denoisers, critics


def action_diffusion(config: DiffusionQLConfig) -> NodeDiffusion:
    """The isotropic action noise process of ``config`` (its schedule and ``K``)."""
    schedule = NoiseSchedule.from_name(config.noise_schedule, config.diffusion_steps)
    return NodeDiffusion(schedule, isotropic=True)


def isotropic_factor(actions: torch.Tensor) -> torch.Tensor:
    """The noise factor ``L_i = I`` for every agent of ``actions (B, n, d)``: ``(B, n, d, d)``."""
    batch, num_agents, action_dim = actions.shape
    identity = torch.eye(action_dim, device=actions.device)
    return identity.expand(batch, num_agents, action_dim, action_dim)


def predicted_clean(
    denoisers: AgentDenoisers,
    nodes: NodeDiffusion,
    noisy_actions: torch.Tensor,
    steps: int | torch.Tensor,
    observations: torch.Tensor,
) -> torch.Tensor:
    """The denoisers' estimate of the clean actions at step ``k``: their own prediction, or
    the one their predicted noise implies (:meth:`NodeDiffusion.clean_from_noise`).

    Args:
        denoisers: the per-agent denoisers.
        nodes: the action noise process.
        noisy_actions: float ``(B, n, d)``, ``a_k``.
        steps: ``k``, an int or long ``(B,)``.
        observations: float ``(B, n, obs_dim)``.

    Returns:
        float ``(B, n, d)`` in ``[-1, 1]``.
    """
    batch = noisy_actions.shape[0]
    step_tensor = nodes.schedule.step_tensor(steps, batch).to(noisy_actions.device)
    output = denoisers(noisy_actions, step_tensor, observations)
    if not denoisers.predicts_noise:
        return output
    return nodes.clean_from_noise(noisy_actions, output, steps, isotropic_factor(noisy_actions))


def reverse_chain(
    denoisers: AgentDenoisers,
    nodes: NodeDiffusion,
    observations: torch.Tensor,
    generator: RandomStream = None,
) -> torch.Tensor:
    """DDPM ancestral sampling of every agent's action, ``a_K ~ N(0, I)`` down to ``a_0``.

    At each step ``k`` the denoisers' :func:`predicted_clean` ``a_hat_0`` gives ``a_{k-1}``,
    drawn from ``q(a_{k-1} | a_k, a_hat_0)``; the last step returns ``a_hat_0`` itself.
    Gradients flow through every step (Diffusion-QL's Q term needs them).

    Args:
        denoisers: the per-agent denoisers.
        nodes: the action noise process.
        observations: float ``(B, n, obs_dim)``.
        generator: the noise's random stream.

    Returns:
        float ``(B, n, d)`` in ``[-1, 1]``.
    """
    batch, num_agents, _ = observations.shape
    device = observations.device
    shape = (batch, num_agents, denoisers.act_dim)
    actions = standard_normal(shape, generator, device)
    factor = isotropic_factor(actions)
    for step in range(nodes.schedule.num_steps, 0, -1):
        predicted = predicted_clean(denoisers, nodes, actions, step, observations)
        actions = nodes.ddpm_step(actions, predicted, step, factor, generator=generator)
    return actions


class DiffusionQLPolicy(JointPolicy):
    """Per-agent diffusion policies scored by per-agent critics.

    Args:
        config: the algorithm's config (schedule, ``action_samples``).
        task: agents and sizes.
        denoisers: the acting (EMA) denoisers.
        critics: the critics that pick among the drawn actions (the target critics).
        seed: the random stream starts here; :meth:`reset` returns to it.

    The policy acts on the device of ``denoisers``.
    """

    RUN_CONFIGS = {"diffusion-ql": DiffusionQLConfig}

    def __init__(
        self,
        config: DiffusionQLConfig,
        task: EnvInfo,
        denoisers: AgentDenoisers,
        critics: DecentralisedCritics,
        seed: int = 0,
    ) -> None:
        super().__init__(task, seed, device=module_device(denoisers))
        self.config = config
        self.denoisers = denoisers
        self.critics = critics
        self.nodes = action_diffusion(config)

    @classmethod
    def from_run(
        cls,
        config: DiffusionQLConfig,
        task: EnvInfo,
        state: Mapping[str, Any],
        device: torch.device,
        seed: int,
    ) -> DiffusionQLPolicy:
        """The run's EMA denoisers and target critics (see :meth:`JointPolicy.from_run`)."""
        denoisers, critics = build_networks(
            config, task, ObservationNormalizer.identity(task.obs_dim)
        )
        denoisers.load_state_dict(state["ema_denoisers"])
        critics.load_state_dict(state["target_critics"])
        denoisers.requires_grad_(False).to(device)
        critics.requires_grad_(False).to(device)
        return cls(config, task, denoisers, critics, seed)

    def joint_actions(self, observations: torch.Tensor) -> torch.Tensor:
        """``action_samples`` chains per environment, one action per agent picked by
        ``softmax(min(Q1', Q2'))``: ``(B, N, obs_dim) -> (B, N, act_dim)``."""
        samples = self.config.action_samples
        batch, num_agents, _ = observations.shape
        repeated = observations.repeat(samples, 1, 1)  # sample-major: row s * B + b
        drawn = reverse_chain(self.denoisers, self.nodes, repeated, self.generator)
        drawn = drawn.view(samples, batch, num_agents, -1)
        if samples == 1:
            return drawn[0]
        inputs = self.critics.inputs(observations)
        q_values = self.critics.min_q(inputs.expand(samples, *inputs.shape), drawn)
        weights = torch.softmax(q_values, dim=0).permute(1, 2, 0).reshape(-1, samples)
        choice = torch.multinomial(weights, 1, generator=self.generator)
        index = choice.view(1, batch, num_agents, 1).expand(1, -1, -1, drawn.shape[-1])
        return drawn.gather(0, index)[0]
