"""The MATD3 training loop on ``vector_env``: collection, updates, evaluation, snapshots,
resumable checkpoints.

A run directory holds:

* ``config.json`` - the :class:`MATD3Config` of the run;
* ``checkpoint.pt`` + ``buffer.npz`` - the latest resumable state (written atomically);
* ``snapshots/step_<n>.pt`` - the actors after every evaluation (what levels are chosen from);
* ``*.pt.sha256.json`` beside each ``.pt`` - its SHA-256 (:mod:`data_tools.common.digests`), checked
  when the checkpoint is resumed and when a snapshot is loaded or exported;
* ``progress.jsonl`` - one line per evaluation: step, mean and std of the team return.

An interrupted run (Ctrl-C included) writes its checkpoint before stopping; ``resume=True``
continues from it. The worlds are not part of a checkpoint: a resumed run starts fresh episodes,
reset with ``seed + step``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

import mcgd_envs
from data_tools.behavior.config import MATD3Config
from data_tools.behavior.matd3 import MATD3
from data_tools.behavior.replay import ReplayBuffer
from data_tools.common.atomic import torch_save_to, write_atomically
from data_tools.common.digests import read_verified, write_with_digest
from data_tools.common.tensor_files import load_tensor_file
from mcgd_envs.rollout import ActFunction, run_episodes

EVAL_SEED_OFFSET = 1_000_000
"""Evaluation worlds are seeded with ``config.seed + EVAL_SEED_OFFSET`` (apart from training)."""


class BehaviorTrainer:
    """Trains MATD3 behaviour policies for one task into ``run_dir``."""

    def __init__(self, config: MATD3Config, run_dir: Path):
        self.config = config
        self.run_dir = Path(run_dir)
        (self.run_dir / "snapshots").mkdir(parents=True, exist_ok=True)
        self.env = mcgd_envs.vector_env(config.env_id, config.num_envs, seed=config.seed)
        self.eval_env = mcgd_envs.vector_env(config.env_id, config.eval_episodes)
        env = self.env
        self.sizes = {
            "num_agents": len(env.possible_agents),
            "obs_dim": env.obs_dim,
            "act_dim": env.act_dim,
            "state_dim": env.state_dim,
        }
        torch.set_num_threads(config.torch_threads)
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        self.learner = MATD3(config, **self.sizes)
        self.buffer = ReplayBuffer(config.buffer_size, **self.sizes)
        self.step = 0

    def resume(self) -> None:
        """Loads ``checkpoint.pt`` and ``buffer.npz`` from the run directory.

        The resumed run may change the fields of ``MATD3Config.ADJUSTABLE_ON_RESUME`` (e.g. a
        larger ``total_steps`` to train on); any other difference is an error.

        Raises:
            DigestMismatchError: ``checkpoint.pt`` does not match its recorded SHA-256.
        """
        data = read_verified(
            self.run_dir / "checkpoint.pt", "restore it from a copy, or train into a new --out."
        )
        saved = load_tensor_file(data, self.run_dir / "checkpoint.pt")
        differing = MATD3Config(**saved["config"]).fixed_fields_differing(self.config)
        if differing:
            raise ValueError(
                f"{self.run_dir} was trained with another config ({', '.join(differing)} "
                f"differ); resume with the same values for these, changing only "
                f"{', '.join(MATD3Config.ADJUSTABLE_ON_RESUME)}, or choose a new --out directory."
            )
        self.learner.load_state_dict(saved["learner"])
        self.rng.bit_generator.state = saved["rng"]
        torch.set_rng_state(saved["torch_rng"])
        self.step = int(saved["step"])
        self.buffer.restore(self.run_dir / "buffer.npz")

    def train(self, progress: bool = True) -> None:
        """Runs until ``config.total_steps``, checkpointing also when interrupted."""
        cfg, env = self.config, self.env
        self.config.save(self.run_dir / "config.json")
        observations, _ = env.reset(seed=cfg.seed + self.step)
        states = env.state()
        update_debt = 0.0
        bar = tqdm(
            total=cfg.total_steps,
            initial=self.step,
            disable=not progress,
            desc=f"MATD3 {cfg.env_id}",
            unit="step",
        )
        try:
            while self.step < cfg.total_steps:
                actions = self._explore(observations, states)
                next_obs, rewards, terminated, truncated, infos = env.step(actions)
                ended = terminated | truncated
                next_states = env.state()
                self.buffer.add(
                    observations=observations,
                    states=states,
                    actions=actions,
                    rewards=rewards,
                    next_observations=np.where(ended[:, None, None], infos["final_obs"], next_obs),
                    next_states=np.where(ended[:, None], infos["final_state"], next_states),
                    terminations=terminated,
                )
                observations, states = next_obs, next_states
                previous, self.step = self.step, self.step + env.num_envs
                if self.step >= cfg.learning_starts:
                    update_debt += env.num_envs * cfg.updates_per_step
                    while update_debt >= 1.0:
                        self.learner.update(self.buffer.sample(cfg.batch_size, self.rng))
                        update_debt -= 1.0
                if self.step // cfg.eval_every > previous // cfg.eval_every:
                    mean = self._evaluate_and_snapshot()
                    bar.set_postfix(eval_return=f"{mean:.1f}")
                if self.step // cfg.checkpoint_every > previous // cfg.checkpoint_every:
                    self.save_checkpoint()
                bar.update(env.num_envs)
        finally:
            bar.close()
            self.save_checkpoint()

    def _explore(self, observations: np.ndarray, states: np.ndarray) -> np.ndarray:
        shape = (self.env.num_envs, self.sizes["num_agents"], self.sizes["act_dim"])
        if self.step < self.config.learning_starts:
            return self.rng.uniform(-1.0, 1.0, size=shape)
        noise = self.rng.normal(0.0, self.config.exploration_noise, size=shape)
        return np.clip(self.learner.act(observations, states) + noise, -1.0, 1.0)

    def _evaluation_policy(self) -> ActFunction:
        """The actor plus ``eval_noise`` Gaussian noise drawn from a generator of its own, seeded
        anew for every evaluation (so evaluating leaves the training noise untouched)."""
        noise_std, act = self.config.eval_noise, self.learner.act
        if noise_std == 0.0:
            return act
        rng = np.random.default_rng(self.config.seed + EVAL_SEED_OFFSET)

        def noisy_act(observations: np.ndarray, states: np.ndarray) -> np.ndarray:
            actions = act(observations, states)
            return np.clip(actions + rng.normal(0.0, noise_std, size=actions.shape), -1.0, 1.0)

        return noisy_act

    def _evaluate_and_snapshot(self) -> float:
        results = run_episodes(
            self.eval_env, self._evaluation_policy(), seed=self.config.seed + EVAL_SEED_OFFSET
        )
        mean, std = float(results.returns.mean()), float(results.returns.std())
        snapshot = {
            "actors": self.learner.actors.state_dict(),
            "sizes": self.sizes,
            "config": vars(self.config).copy(),
            "step": self.step,
            "eval_return_mean": mean,
            "eval_return_std": std,
        }
        write_with_digest(
            self.run_dir / "snapshots" / f"step_{self.step:09d}.pt", torch_save_to(snapshot)
        )
        with open(self.run_dir / "progress.jsonl", "a") as log:
            log.write(
                json.dumps({"step": self.step, "return_mean": mean, "return_std": std}) + "\n"
            )
        return mean

    def save_checkpoint(self) -> None:
        """Writes the resumable state (networks, optimisers, generators, buffer) atomically."""
        write_atomically(self.run_dir / "buffer.npz", self.buffer.save)
        state = {
            "config": vars(self.config).copy(),
            "step": self.step,
            "learner": self.learner.state_dict(),
            "rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
        }
        write_with_digest(self.run_dir / "checkpoint.pt", torch_save_to(state))
