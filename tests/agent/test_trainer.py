import dataclasses
import json

import numpy as np
import pytest
import torch

from mcgd_agent import MCGDPolicy
from mcgd_agent.base.checkpoint import load_checkpoint
from mcgd_agent.training.algorithms import algorithm
from mcgd_agent.training.trainer import Trainer

from .agent_testing import TINY, TINY_TRAIN, interrupt_at_step, write_scripted_spread


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 20, seed=0)


@pytest.fixture(scope="module")
def other_dataset(tmp_path_factory):
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "other.h5", 20, seed=1)


def parameters(module):
    return torch.cat([p.detach().flatten() for p in module.parameters()])


def tensors(value):
    """Every tensor in a nested state (dicts, lists, tuples), in a fixed order."""
    if isinstance(value, torch.Tensor):
        yield value
    elif isinstance(value, dict):
        for key in sorted(value, key=str):
            yield from tensors(value[key])
    elif isinstance(value, (list, tuple)):
        for item in value:
            yield from tensors(item)


def progress(run_dir, kind):
    lines = (run_dir / "progress.jsonl").read_text().splitlines()
    return [record for record in map(json.loads, lines) if record["kind"] == kind]


def test_a_loaded_policy_acts_exactly_like_the_trained_one(dataset, tmp_path):
    trainer = Trainer(dataset, tmp_path, "mcgd", TINY_TRAIN, TINY)
    assert trainer.train(progress=False)
    observations = np.random.default_rng(0).normal(size=(4, 3, 18)).astype(np.float32)
    trained = trainer.learner.make_policy(seed=3).act(observations)
    loaded = MCGDPolicy.load(tmp_path, seed=3)
    assert np.array_equal(loaded.act(observations), trained)
    assert not np.array_equal(MCGDPolicy.load(tmp_path, seed=4).act(observations), trained)
    loaded.reset()
    assert np.array_equal(loaded.act(observations), trained)


def test_the_dict_interface_acts_for_one_environment(dataset, tmp_path):
    Trainer(dataset, tmp_path, "mcgd", TINY_TRAIN, TINY).train(progress=False)
    policy = MCGDPolicy.load(tmp_path, seed=0)
    observations = np.random.default_rng(0).normal(size=(1, 3, 18)).astype(np.float32)
    batched = policy.act(observations)[0]
    policy.reset()
    actions = policy.act({f"agent_{i}": observations[0, i] for i in (2, 0, 1)})
    assert list(actions) == ["agent_0", "agent_1", "agent_2"]
    assert np.array_equal(np.stack(list(actions.values())), batched)
    with pytest.raises(ValueError, match="exactly the agents"):
        policy.act({"agent_0": observations[0, 0]})
    with pytest.raises(ValueError, match=r"shape \(B, 3, 18\)"):
        policy.act(observations[:, :2])


def test_resume_continues_the_step_count_and_matches_an_uninterrupted_run(dataset, tmp_path):
    config = dataclasses.replace(TINY_TRAIN, steps=12, log_every=4, checkpoint_every=3)
    whole = Trainer(dataset, tmp_path / "whole", "mcgd", config, TINY)
    whole.train(progress=False)
    first = Trainer(dataset, tmp_path / "split", "mcgd", dataclasses.replace(config, steps=6), TINY)
    first.train(progress=False)
    assert load_checkpoint(tmp_path / "split")["step"] == 6
    resumed = Trainer.resume(dataset, tmp_path / "split", steps=12)
    assert resumed.step == 6
    resumed.train(progress=False)
    assert resumed.step == 12
    assert torch.equal(parameters(resumed.learner.denoiser), parameters(whole.learner.denoiser))
    assert torch.equal(parameters(resumed.learner.critics), parameters(whole.learner.critics))
    assert progress(tmp_path / "split", "train") == progress(tmp_path / "whole", "train")


def test_resume_on_another_dataset_is_refused(dataset, other_dataset, tmp_path):
    Trainer(dataset, tmp_path, "mcgd", TINY_TRAIN, TINY).train(progress=False)
    with pytest.raises(ValueError, match="SHA-256.*resume with the original dataset"):
        Trainer.resume(other_dataset, tmp_path)


def test_ctrl_c_stops_after_the_step_and_saves_a_checkpoint(dataset, tmp_path):
    trainer = Trainer(dataset, tmp_path, "mcgd", dataclasses.replace(TINY_TRAIN, steps=50), TINY)
    interrupt_at_step(trainer, 4)
    assert trainer.train(progress=False) is False
    assert load_checkpoint(tmp_path)["step"] == 4
    assert Trainer.resume(dataset, tmp_path).step == 4


def test_evaluation_logs_the_team_return_in_the_dataset_environment(dataset, tmp_path):
    config = dataclasses.replace(TINY_TRAIN, steps=4, eval_every=2, eval_episodes=2)
    Trainer(dataset, tmp_path, "mcgd", config, TINY).train(progress=False)
    evaluations = progress(tmp_path, "eval")
    assert [record["step"] for record in evaluations] == [2, 4]
    assert all(40 < record["return_mean"] < 800 for record in evaluations)


def test_a_checkpoint_holds_configs_task_and_dataset_fingerprint(dataset, tmp_path):
    Trainer(dataset, tmp_path, "mcgd", TINY_TRAIN, TINY).train(progress=False)
    checkpoint = load_checkpoint(tmp_path)
    assert checkpoint["algo"] == "mcgd"
    assert checkpoint["algo_config"] == dataclasses.asdict(TINY)
    assert checkpoint["train_config"] == dataclasses.asdict(TINY_TRAIN)
    assert checkpoint["task"]["env_id"] == "mcgd/Spread-v0"
    assert len(checkpoint["dataset"]["sha256"]) == 64
    stored = json.loads((tmp_path / "config.json").read_text())
    assert stored["algo"] == "mcgd" and stored["q_weight"] == TINY.q_weight


def test_a_missing_run_directory_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        MCGDPolicy.load(tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match="holds no checkpoint.pt"):
        MCGDPolicy.load(tmp_path)


def test_an_unknown_evaluation_env_fails_before_training(tmp_path):
    path = write_scripted_spread(tmp_path / "x.h5", 2, seed=0, recorded_env_id="mcgd/Nowhere-v0")
    config = dataclasses.replace(TINY_TRAIN, eval_every=5)
    with pytest.raises(ValueError, match="Unknown environment id 'mcgd/Nowhere-v0'"):
        Trainer(path, tmp_path / "run", "mcgd", config, TINY)
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("algo", ["mcgd", "diffusion-ql", "omar", "matd3bc", "bc"])
def test_evaluating_during_training_leaves_the_training_unchanged(dataset, tmp_path, algo):
    algo_config = TINY if algo == "mcgd" else algorithm(algo).config_class()
    learners = []
    for eval_every in (0, 2):
        config = dataclasses.replace(TINY_TRAIN, steps=4, eval_every=eval_every, eval_episodes=2)
        trainer = Trainer(dataset, tmp_path / str(eval_every), algo, config, algo_config)
        trainer.train(progress=False)
        learners.append(trainer.learner.state_dict())
    assert len(progress(tmp_path / "2", "eval")) == 2
    without, with_evaluations = (list(tensors(state)) for state in learners)
    assert len(without) == len(with_evaluations) > 10
    assert all(torch.equal(a, b) for a, b in zip(without, with_evaluations))


def test_timing_sums_the_training_time_of_every_resume(dataset, tmp_path, monkeypatch):
    from mcgd_agent.training import trainer as trainer_module

    clock = iter(range(1000))
    monkeypatch.setattr(trainer_module.time, "perf_counter", lambda: float(next(clock)))
    Trainer(dataset, tmp_path, "mcgd", dataclasses.replace(TINY_TRAIN, steps=3), TINY).train(
        progress=False
    )
    assert json.loads((tmp_path / "timing.json").read_text()) == {"train_seconds": 1.0}
    resumed = Trainer.resume(dataset, tmp_path, steps=6)
    assert resumed.train_seconds == 1.0
    resumed.train(progress=False)
    assert json.loads((tmp_path / "timing.json").read_text()) == {"train_seconds": 2.0}
    assert load_checkpoint(tmp_path)["train_seconds"] == 2.0
