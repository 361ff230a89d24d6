"""What every baseline must do: learn on a fixed batch, reproduce itself from a seed, act in the
action box, survive a checkpoint and a resume."""

import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from mcgd_agent.baselines.actor_policy import ActorPolicy
from mcgd_agent.baselines.diffusion_policy import DiffusionQLPolicy
from mcgd_agent.baselines.learner import BaselineLearner
from mcgd_agent.training.algorithms import algorithm, load_policy
from mcgd_agent.training.trainer import Trainer

from ..agent_testing import TINY_TRAIN, random_batch, random_task, write_scripted_spread
from .baseline_testing import BASELINES, TINY_CONFIGS, make_learner, network_parameters

FALLING_LOSSES = {
    "bc": ("action_loss",),
    "matd3bc": ("critic_loss", "action_loss"),
    "omar": ("critic_loss", "actor_loss"),
    "diffusion-ql": ("critic_loss", "action_loss"),
}
"""The losses that a short training on scripted Spread data must lower by a fifth or more."""


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 20, seed=0)


def train(dataset, run_dir, algo, steps=10, log_every=5):
    config = dataclasses.replace(TINY_TRAIN, steps=steps, batch_size=32, log_every=log_every)
    trainer = Trainer(dataset, run_dir, algo, config, TINY_CONFIGS[algo])
    assert trainer.train(progress=False)
    return trainer


def observations(batch_size, seed=0):
    return np.random.default_rng(seed).normal(size=(batch_size, 3, 18)).astype(np.float32)


@pytest.mark.parametrize("algo", BASELINES)
def test_losses_fall_over_a_short_training(dataset, tmp_path, algo):
    train(dataset, tmp_path, algo, steps=120, log_every=30)
    lines = (tmp_path / "progress.jsonl").read_text().splitlines()
    first, last = json.loads(lines[0]), json.loads(lines[-1])
    for name in FALLING_LOSSES[algo]:
        assert last[name] < first[name] - 0.2 * abs(first[name]), (name, first, last)


@pytest.mark.parametrize("algo", BASELINES)
def test_updates_are_reproducible_for_a_seed_and_differ_across_seeds(algo):
    batch = random_batch(random_task(), 16, seed=3)
    probe = torch.as_tensor(observations(5, seed=1)[:, :, :6])
    runs = []
    for seed in (0, 0, 1):
        learner = make_learner(algo, seed=seed)
        losses = [learner.update(batch) for _ in range(3)]
        policy = learner.make_policy(seed=2)
        runs.append((losses, network_parameters(learner), policy.act(probe.numpy())))
    assert runs[0][0] == runs[1][0]
    assert torch.equal(runs[0][1], runs[1][1])
    assert np.array_equal(runs[0][2], runs[1][2])
    assert not torch.equal(runs[0][1], runs[2][1])


@pytest.mark.parametrize("algo", BASELINES)
def test_actions_are_float32_of_the_task_shape_inside_the_box(algo):
    task = random_task(num_agents=3, obs_dim=6, act_dim=2)
    policy = make_learner(algo, task=task).make_policy(seed=0)
    actions = policy.act(observations(7)[:, :, :6] * 10)
    assert actions.shape == (7, 3, 2) and actions.dtype == np.float32
    assert np.abs(actions).max() <= 1.0
    with pytest.raises(ValueError, match=r"shape \(B, 3, 6\)"):
        policy.act(observations(7)[:, :2, :6])


@pytest.mark.parametrize("algo", BASELINES)
def test_a_loaded_policy_acts_exactly_like_the_trained_one(dataset, tmp_path, algo):
    trainer = train(dataset, tmp_path, algo)
    probe = observations(4)
    trained = trainer.learner.make_policy(seed=3).act(probe)
    loaded = load_policy(tmp_path, seed=3)
    assert type(loaded) is algorithm(algo).policy_class
    assert np.array_equal(loaded.act(probe), trained)
    loaded.reset()
    assert np.array_equal(loaded.act(probe), trained)
    loaded.reset()
    one = loaded.act({f"agent_{i}": probe[0, i] for i in (2, 0, 1)})
    loaded.reset()
    assert list(one) == ["agent_0", "agent_1", "agent_2"]
    assert np.array_equal(np.stack(list(one.values())), loaded.act_batch(probe[:1])[0])


def test_diffusion_ql_actions_depend_on_the_seed_and_reset_restarts_them(dataset, tmp_path):
    train(dataset, tmp_path, "diffusion-ql")
    policy = load_policy(tmp_path, seed=0)
    first, second = policy.act(observations(4)), policy.act(observations(4))
    assert not np.array_equal(first, second)
    policy.reset()
    assert np.array_equal(policy.act(observations(4)), first)
    policy.reset(seed=1)
    assert not np.array_equal(policy.act(observations(4)), first)


@pytest.mark.parametrize("algo", BASELINES)
def test_resume_matches_an_uninterrupted_run(dataset, tmp_path, algo):
    whole = train(dataset, tmp_path / "whole", algo, steps=8, log_every=2)
    train(dataset, tmp_path / "split", algo, steps=3, log_every=2)
    resumed = Trainer.resume(dataset, tmp_path / "split", steps=8)
    resumed.train(progress=False)
    assert torch.equal(network_parameters(resumed.learner), network_parameters(whole.learner))
    logs = [
        (run / "progress.jsonl").read_text() for run in (tmp_path / "whole", tmp_path / "split")
    ]
    assert logs[0] == logs[1]


def test_a_policy_class_refuses_another_algorithms_run(dataset, tmp_path):
    train(dataset, tmp_path / "dql", "diffusion-ql", steps=2)
    train(dataset, tmp_path / "bc", "bc", steps=2)
    with pytest.raises(ValueError, match="holds a 'diffusion-ql' run, not one of"):
        ActorPolicy.load(tmp_path / "dql")
    with pytest.raises(ValueError, match=r"holds a 'bc' run, not one of \['diffusion-ql'\]"):
        DiffusionQLPolicy.load(tmp_path / "bc")
    with pytest.raises(FileNotFoundError, match="holds no checkpoint.pt"):
        ActorPolicy.load(tmp_path)


def test_actions_outside_the_box_are_refused_with_the_fix():
    dataset = SimpleNamespace(path="wide.h5", actions=np.array([[[0.5, -1.5]]]))
    with pytest.raises(ValueError, match=r"'wide.h5' has actions up to \|a\| = 1.5.*rescale"):
        BaselineLearner.check_dataset(TINY_CONFIGS["bc"], dataset)
    BaselineLearner.check_dataset(TINY_CONFIGS["bc"], SimpleNamespace(actions=-np.ones((2, 3, 2))))
