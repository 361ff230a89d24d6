"""The behaviour-policy trainer: snapshots, resumable checkpoints, and the choice of levels."""

import json
from pathlib import Path

import numpy as np
import pytest

from data_tools.behavior.config import MATD3Config
from data_tools.behavior.levels import SnapshotRecord, choose_levels
from data_tools.behavior.trainer import BehaviorTrainer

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
    assert sorted(p.name for p in (tmp_path / "snapshots").iterdir()) == [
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
    with pytest.raises(ValueError, match="another config"):
        BehaviorTrainer(other, tmp_path).resume()


def test_levels_are_the_first_snapshots_reaching_their_share_of_the_gain():
    returns = [0.0, 20.0, 45.0, 60.0, 100.0, 90.0]
    records = [SnapshotRecord(Path(f"s{i}.pt"), 10 * (i + 1), r) for i, r in enumerate(returns)]
    mpe = choose_levels(records, "mpe", random_mean=0.0)
    assert (mpe["expert"].step, mpe["medium"].step) == (50, 40)  # 100 best; 60 first >= 50
    mujoco = choose_levels(records, "mamujoco", random_mean=0.0)
    assert (mujoco["good"].step, mujoco["medium"].step, mujoco["poor"].step) == (50, 30, 20)
