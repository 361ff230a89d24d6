"""Shared pieces of the baseline tests: small configs of every baseline and learners built from
them (batches and Spread datasets come from :mod:`tests.agent.agent_testing`)."""

from __future__ import annotations

import dataclasses

import torch

from mcgd_agent.baselines.config import BCConfig, DiffusionQLConfig, MATD3BCConfig, OMARConfig
from mcgd_agent.training.algorithms import algorithm
from mcgd_envs.policies import EnvInfo

from ..agent_testing import random_task

TINY_CONFIGS = {
    "bc": BCConfig(actor_hidden_dim=32, actor_lr=3e-3),
    "matd3bc": MATD3BCConfig(
        actor_hidden_dim=32, critic_hidden_dim=32, actor_lr=3e-3, critic_lr=3e-3
    ),
    "omar": OMARConfig(actor_hidden_dim=32, critic_hidden_dim=32, actor_lr=3e-3, critic_lr=3e-3),
    "diffusion-ql": DiffusionQLConfig(
        denoiser_hidden_dim=32,
        critic_hidden_dim=32,
        denoiser_lr=3e-3,
        critic_lr=3e-3,
        ema_start=0,
        action_samples=4,
    ),
}
"""Configs small enough to train a few steps in well under a second."""

BASELINES = tuple(TINY_CONFIGS)


def make_learner(algo: str, seed: int = 0, task: EnvInfo | None = None, **changes):
    """The learner of ``algo`` with its tiny config (and ``changes``), unit statistics."""
    task = task or random_task()
    config = dataclasses.replace(TINY_CONFIGS[algo], **changes)
    mean, std = torch.zeros(task.obs_dim), torch.ones(task.obs_dim)
    return algorithm(algo).learner_class(config, task, mean, std, seed)


def parameters(module: torch.nn.Module) -> torch.Tensor:
    """All parameters of ``module`` as one flat tensor."""
    return torch.cat([p.detach().flatten() for p in module.parameters()])


def network_parameters(learner) -> torch.Tensor:
    """The parameters of every network a learner checkpoints (optimisers left out), flat."""
    names = [name for name in learner.state_names if not name.endswith("optimizer")]
    return torch.cat([parameters(getattr(learner, name)) for name in names])
