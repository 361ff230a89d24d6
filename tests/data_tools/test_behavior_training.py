"""The behaviour-policy trainer: snapshots, resumable checkpoints, and the choice of levels."""

import json
from pathlib import Path

import numpy as np
import pytest

import mcgd_envs
from data_tools.behavior.config import MATD3Config
from data_tools.behavior.levels import (
    SnapshotRecord,
    choose_levels,
    export_levels,
    read_snapshots,
    rescore_snapshots,
)
from data_tools.behavior.policy import BehaviorPolicy
from data_tools.behavior.trainer import BehaviorTrainer
from mcgd_envs.rollout import run_episodes

SHORT = MATD3Config(
    env_id="mcgd/Spread-v0",
    total_steps=400,
    learning_starts=200,
    eval_every=200,
    checkpoint_every=200,
    num_envs=8,
    eval_episodes=2,
    buffer_size=1000,
)


def test_run_writes_a_snapshot_per_evaluation_and_a_resumable_checkpoint(tmp_path):
    BehaviorTrainer(SHORT, tmp_path).train(progress=False)
    steps = [
        json.loads(line)["step"] for line in (tmp_path / "progress.jsonl").read_text().splitlines()
    ]
    assert steps == [200, 400]
    assert sorted(p.name for p in (tmp_path / "snapshots").glob("*.pt")) == [
        "step_000000200.pt",
        "step_000000400.pt",
    ]
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]
    resumed = BehaviorTrainer(SHORT, tmp_path)
    resumed.resume()
    assert resumed.step == 400 and resumed.buffer.size == 400
    finished = BehaviorTrainer(SHORT, tmp_path)
    finished.resume()
    np.testing.assert_array_equal(
        resumed.buffer.arrays["actions"], finished.buffer.arrays["actions"]
    )


def test_resume_with_another_config_is_a_clear_error(tmp_path):
    BehaviorTrainer(SHORT, tmp_path).train(progress=False)
    other = MATD3Config(**{**vars(SHORT), "gamma": 0.5})
    with pytest.raises(ValueError, match=r"another config \(gamma differ\)"):
        BehaviorTrainer(other, tmp_path).resume()


def test_a_resumed_run_may_train_longer_with_other_noise(tmp_path):
    BehaviorTrainer(SHORT, tmp_path).train(progress=False)
    longer = MATD3Config(**{**vars(SHORT), "total_steps": 600, "exploration_noise": 0.3})
    resumed = BehaviorTrainer(longer, tmp_path)
    resumed.resume()
    assert resumed.step == 400
    resumed.train(progress=False)
    steps = [
        json.loads(line)["step"] for line in (tmp_path / "progress.jsonl").read_text().splitlines()
    ]
    assert steps == [200, 400, 600] and resumed.buffer.size == 600
    assert MATD3Config.load(tmp_path / "config.json") == longer


def test_evaluation_noise_is_added_to_the_actor_and_seeded_per_evaluation(tmp_path):
    noisy = BehaviorTrainer(
        MATD3Config(**{**vars(SHORT), "eval_noise": 0.5, "eval_episodes": 100}), tmp_path
    )
    observations, _ = noisy.eval_env.reset(seed=0)
    states = noisy.eval_env.state()
    clean = noisy.learner.act(observations, states)
    first = noisy._evaluation_policy()(observations, states)
    again = noisy._evaluation_policy()(observations, states)
    np.testing.assert_array_equal(first, again)
    assert 0.4 < np.std(first - clean) < 0.55  # 600 draws of 0.5 noise, clipped to [-1, 1]
    assert np.abs(first).max() <= 1.0
    deterministic = BehaviorTrainer(SHORT, tmp_path / "deterministic")
    assert deterministic._evaluation_policy() == deterministic.learner.act


def test_levels_are_the_first_snapshots_reaching_their_share_of_the_gain():
    returns = [0.0, 20.0, 45.0, 60.0, 100.0, 90.0]
    records = [SnapshotRecord(Path(f"s{i}.pt"), 10 * (i + 1), r) for i, r in enumerate(returns)]
    mpe = choose_levels(records, "mpe", random_mean=0.0)
    assert (mpe["expert"].step, mpe["medium"].step) == (50, 40)  # 100 best; 60 first >= 50
    mujoco = choose_levels(records, "mamujoco", random_mean=0.0)
    assert (mujoco["good"].step, mujoco["medium"].step, mujoco["poor"].step) == (50, 30, 20)


def test_rescoring_measures_every_snapshot_with_the_rollout_noise(tmp_path):
    BehaviorTrainer(SHORT, tmp_path).train(progress=False)
    records = read_snapshots(tmp_path)
    rescored = rescore_snapshots(records, SHORT.env_id, episodes=4, noise_std=0.1, seed=SHORT.seed)
    assert [r.step for r in rescored] == [200, 400]
    for record, new in zip(records, rescored):
        policy = BehaviorPolicy.load(record.path, noise_std=0.1)
        act = policy.with_noise_from(np.random.default_rng(SHORT.seed))
        env = mcgd_envs.vector_env(SHORT.env_id, 4)
        expected = run_episodes(env, act, seed=SHORT.seed).returns.mean()
        assert new.return_mean == pytest.approx(expected, abs=1e-9)
        assert new.return_mean != pytest.approx(record.return_mean, abs=1e-6)  # 2 noiseless eps
    folder = export_levels(tmp_path, tmp_path / "levels", episodes=2, rescore_episodes=4)
    summary = json.loads((folder / "levels.json").read_text())
    assert summary["rescored"] == {"episodes": 4, "noise_std": 0.1}
    best = max(rescored, key=lambda r: r.return_mean)
    assert summary["levels"]["expert"]["eval_return"] == pytest.approx(best.return_mean)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("total_steps", -1, "total_steps must be at least 1, got -1"),
        ("actor_lr", 0.0, "actor_lr must be positive"),
        ("gamma", 1.5, r"gamma must be in \[0, 1\]"),
        ("exploration_noise", -0.1, "exploration_noise must be 0 or more"),
    ],
)
def test_config_values_out_of_range_are_named(field, value, message):
    with pytest.raises(ValueError, match=message):
        MATD3Config(**{**vars(SHORT), field: value})
