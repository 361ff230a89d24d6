"""Training on a small scripted Spread dataset (200 episodes of 25 steps) lowers L_ce and the
action error, and the policy beats uniform random actions in mcgd/Spread-v0."""

import dataclasses
import json

import numpy as np
import pytest

import mcgd_envs
from mcgd_agent.mcgd.config import MCGDConfig
from mcgd_agent.training.trainer import Trainer
from mcgd_envs.rollout import run_episodes

from .agent_testing import TINY, TINY_TRAIN, write_scripted_spread

EVAL_EPISODES = 20
EVAL_SEED = 500


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 200, seed=0)


@pytest.fixture(scope="module")
def random_return():
    env = mcgd_envs.vector_env("mcgd/Spread-v0", EVAL_EPISODES, seed=EVAL_SEED)
    rng = np.random.default_rng(0)
    uniform = lambda observations, states: rng.uniform(-1, 1, (EVAL_EPISODES, 3, 2))  # noqa: E731
    return run_episodes(env, uniform, seed=EVAL_SEED).returns.mean()


def train(dataset, run_dir, config, steps, batch_size):
    loop = dataclasses.replace(
        TINY_TRAIN, steps=steps, batch_size=batch_size, log_every=steps // 10
    )
    trainer = Trainer(dataset, run_dir, "mcgd", loop, config)
    assert trainer.train(progress=False)
    lines = (run_dir / "progress.jsonl").read_text().splitlines()
    windows = [record for record in map(json.loads, lines) if record["kind"] == "train"]
    env = mcgd_envs.vector_env("mcgd/Spread-v0", EVAL_EPISODES, seed=EVAL_SEED)
    policy = trainer.learner.make_policy(seed=0)
    return windows, run_episodes(env, policy.act, seed=EVAL_SEED).returns.mean()


def test_short_training_lowers_both_losses_and_beats_random(dataset, random_return, tmp_path):
    config = dataclasses.replace(TINY, denoiser_lr=3e-3, critic_lr=3e-3, ema_start=500)
    windows, team_return = train(dataset, tmp_path, config, steps=500, batch_size=64)
    first, last = windows[0], windows[-1]
    assert last["action_loss"] < 0.8 * first["action_loss"]
    assert last["edge_loss"] < 0.7 * first["edge_loss"]
    assert team_return > random_return + 100


@pytest.mark.slow
def test_default_sized_agent_learns_spread(dataset, random_return, tmp_path):
    config = MCGDConfig(ema_start=1000)
    windows, team_return = train(dataset, tmp_path, config, steps=1000, batch_size=256)
    first, last = windows[0], windows[-1]
    assert last["action_loss"] < 0.7 * first["action_loss"]
    # L_ce about halves over the 1,000 steps at the defaults (0.305 -> 0.153 measured)
    assert last["edge_loss"] < 0.6 * first["edge_loss"]
    assert team_return > random_return + 150
