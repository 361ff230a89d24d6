"""A centralised behaviour policy trained on Ant 2x4 acts in Ant 4x2: the same joint actions,
hence the same trajectory, and levels exported for the other partition."""

import json

import numpy as np
import pytest

import mcgd_envs
from data_tools.behavior.config import MATD3Config
from data_tools.behavior.levels import export_levels
from data_tools.behavior.policy import BehaviorPolicy
from data_tools.behavior.trainer import BehaviorTrainer

TINY_ANT = MATD3Config(
    env_id="mcgd/Ant-2x4-v0",
    total_steps=40,
    learning_starts=20,
    eval_every=20,
    checkpoint_every=40,
    num_envs=4,
    eval_episodes=1,
    buffer_size=100,
    batch_size=8,
    hidden_dim=16,
    centralised_actor=True,
)


@pytest.fixture(scope="module")
def ant_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("ant-run")
    BehaviorTrainer(TINY_ANT, run_dir).train(progress=False)
    return run_dir


def test_the_2x4_policy_drives_ant_4x2_along_the_same_trajectory(ant_run):
    policy = BehaviorPolicy.load(ant_run / "snapshots" / "step_000000040.pt")
    source = mcgd_envs.vector_env("mcgd/Ant-2x4-v0", 2, seed=3)
    target = mcgd_envs.vector_env("mcgd/Ant-4x2-v0", 2, seed=3)
    source_obs, _ = source.reset(seed=3)
    target_obs, _ = target.reset(seed=3)
    for _ in range(30):
        np.testing.assert_array_equal(source.state(), target.state())
        source_actions = policy.act(source_obs, source.state())
        target_actions = policy.act(target_obs, target.state())
        assert source_actions.shape == (2, 2, 4) and target_actions.shape == (2, 4, 2)
        np.testing.assert_array_equal(source_actions.reshape(2, -1), target_actions.reshape(2, -1))
        source_obs, source_rewards, *_ = source.step(source_actions)
        target_obs, target_rewards, *_ = target.step(target_actions)
        np.testing.assert_array_equal(source_rewards.mean(1), target_rewards.mean(1))


def test_levels_exported_for_the_other_partition_name_it(ant_run, tmp_path):
    folder = export_levels(ant_run, tmp_path, episodes=2, env_id="mcgd/Ant-4x2-v0")
    summary = json.loads((folder / "levels.json").read_text())
    assert summary["env_id"] == "mcgd/Ant-4x2-v0"
    assert summary["training"]["env_id"] == "mcgd/Ant-2x4-v0"
    assert sorted(summary["levels"]) == ["good", "medium", "poor"]


def test_a_per_agent_run_cannot_serve_another_partition(ant_run, tmp_path):
    config = json.loads((ant_run / "config.json").read_text())
    per_agent = tmp_path / "per-agent"
    per_agent.mkdir()
    (per_agent / "config.json").write_text(json.dumps({**config, "centralised_actor": False}))
    with pytest.raises(ValueError, match="--centralised-actor"):
        export_levels(per_agent, tmp_path / "out", episodes=2, env_id="mcgd/Ant-4x2-v0")


def test_a_task_of_another_robot_is_refused(ant_run, tmp_path):
    with pytest.raises(ValueError, match="differ in"):
        export_levels(ant_run, tmp_path, episodes=2, env_id="mcgd/HalfCheetah-2x3-v0")
