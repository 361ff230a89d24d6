"""Shared pieces of the agent tests: small MCGD configs, random batches, and small Spread datasets
from a scripted policy.

The scripted policy sends every agent to the landmark of its own index (offsets at observation
entries ``4 + 2 i``), damped by its velocity, with Gaussian noise; it scores about 495 per
episode against 160 for uniform random actions.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

import mcgd_envs
from data_tools import write_dataset
from mcgd_agent.experiments.suites import Suite, TaskPlan
from mcgd_agent.mcgd.config import MCGDConfig
from mcgd_agent.training.config import TrainConfig
from mcgd_envs.policies import EnvInfo

torch.set_num_threads(1)  # tiny networks: one thread is fastest, and two stall on a busy machine

TINY = MCGDConfig(
    diffusion_steps=25,
    noise_schedule="linear",
    denoiser_lr=2e-4,
    critic_lr=3e-4,
    q_weight=1.0,
    hidden_dim=32,
    num_heads=2,
    critic_hidden_dim=32,
    sampling_steps=5,
    target_sampling_steps=2,
    num_candidates=8,
    ema_start=0,
)
"""A config small enough to train a few steps in well under a second (its schedule, learning
rates and Q weight are the defaults the recorded fingerprints and measured tests were made with)."""

TINY_TRAIN = TrainConfig(steps=10, batch_size=16, eval_every=0, checkpoint_every=1_000, log_every=5)
"""A loop of a few steps, no evaluation."""


def random_task(num_agents: int = 3, obs_dim: int = 6, act_dim: int = 2) -> EnvInfo:
    """A task of ``num_agents`` agents of the given sizes."""
    agents = tuple(f"agent_{i}" for i in range(num_agents))
    return EnvInfo("mcgd/Spread-v0", agents, obs_dim, act_dim, num_agents * obs_dim)


def random_batch(task: EnvInfo, batch_size: int, seed: int) -> dict[str, torch.Tensor]:
    """A batch of random transitions of ``task``, as an update reads it."""
    stream = torch.Generator().manual_seed(seed)
    shape = (batch_size, task.num_agents)
    return {
        "observations": torch.randn(*shape, task.obs_dim, generator=stream),
        "actions": torch.rand(*shape, task.act_dim, generator=stream) * 2 - 1,
        "rewards": torch.randn(*shape, generator=stream),
        "next_observations": torch.randn(*shape, task.obs_dim, generator=stream),
        "terminations": (torch.rand(batch_size, generator=stream) < 0.2).float(),
    }


ENV_ID = "mcgd/Spread-v0"
GAIN = 3.0
"""Action per unit of landmark offset (saturates beyond 1/3)."""


def scripted_actions(
    observations: np.ndarray, noise: float, rng: np.random.Generator
) -> np.ndarray:
    """``(B, 3, 18) -> (B, 3, 2)``: agent ``i`` towards landmark ``i``, plus ``N(0, noise^2)``."""
    agents = np.arange(observations.shape[1])
    offsets = np.stack([observations[:, i, 4 + 2 * i : 6 + 2 * i] for i in agents], axis=1)
    velocity = observations[:, :, 0:2]
    actions = np.clip(GAIN * offsets - velocity, -1, 1)
    return np.clip(actions + rng.normal(0.0, noise, actions.shape), -1, 1)


def write_scripted_spread(
    path: Path, episodes: int, seed: int, noise: float = 0.3, recorded_env_id: str = ENV_ID
) -> Path:
    """Rolls out ``episodes`` episodes (one per world, world ``b`` seeded ``seed + b``) and
    writes them to ``path``, recording ``recorded_env_id`` as their environment."""
    env = mcgd_envs.vector_env(ENV_ID, episodes, seed=seed)
    rng = np.random.default_rng(seed)
    observations, _ = env.reset(seed=seed)
    steps: dict[str, list[np.ndarray]] = {key: [] for key in ("obs", "act", "rew", "state")}
    done = np.zeros(episodes, dtype=bool)
    while not done.any():
        actions = scripted_actions(observations, noise, rng)
        steps["obs"].append(observations)
        steps["state"].append(env.state())
        steps["act"].append(actions)
        observations, rewards, terminated, truncated, infos = env.step(actions)
        steps["rew"].append(rewards)
        done = terminated | truncated
    length = len(steps["obs"])

    def episode_major(key: str) -> np.ndarray:
        stacked = np.stack(steps[key], axis=1)  # (E, T, ...)
        return stacked.reshape(episodes * length, *stacked.shape[2:])

    last = np.zeros((episodes, length), dtype=bool)
    last[:, -1] = True
    episodes_data = {
        "lengths": np.full(episodes, length),
        "observations": episode_major("obs"),
        "actions": episode_major("act"),
        "rewards": episode_major("rew"),
        "terminations": np.zeros(episodes * length, dtype=bool),
        "truncations": last.reshape(-1),
        "states": episode_major("state"),
        "final_observations": infos["final_obs"],
        "final_states": infos["final_state"],
        "seeds": seed + np.arange(episodes),
    }
    return write_dataset(
        path,
        episodes_data,
        env_id=recorded_env_id,
        agents=env.possible_agents,
        quality="medium",
        behavior_policy={"name": "scripted-own-landmark", "gain": GAIN, "noise": noise},
        seed=seed,
    )


def record_adjacencies(denoiser: torch.nn.Module) -> list[torch.Tensor]:
    """The adjacency of every later prediction of ``denoiser`` (its ``forward`` and the sampler's
    calls of its ``weights``), appended to the returned list."""
    seen: list[torch.Tensor] = []
    weights = denoiser.weights

    def recording_weights(num_agents: int):
        predict = weights(num_agents)

        def recording_predict(*args):
            seen.append(args[1].clone())
            return predict(*args)

        return recording_predict

    denoiser.weights = recording_weights
    return seen


TINY_SUITE = Suite(
    "tiny",
    (TaskPlan("mcgd/Spread-v0", "expert", dataset_episodes=8, train_steps=6, eval_episodes=2),),
    methods=("mcgd", "bc"),
    seeds=(0, 1),
)
"""A reproduction suite of seconds: 8 Spread episodes, 6 training steps, MCGD and BC, 2 seeds."""


def interrupt_at_step(run: Any, step: int) -> None:
    """Makes ``run``'s learner send this process SIGINT (Ctrl-C) in the update that the loop
    counts as ``step``: ``run`` (a trainer or a stack) stops there with its checkpoint."""
    update: Callable[..., Any] = run.learner.update

    def update_then_interrupt(batch: Any) -> Any:
        losses = update(batch)
        if run.step == step - 1:  # the loop counts this update once it returns
            os.kill(os.getpid(), signal.SIGINT)
        return losses

    run.learner.update = update_then_interrupt
