"""The Gymnasium joint view: concatenated actions, the team reward, clear shape errors."""

import gymnasium
import numpy as np
import pytest

import mcgd_envs


def test_joint_step_equals_the_parallel_step_with_split_actions():
    joint = gymnasium.make("mcgd/Spread-v0")
    parallel = mcgd_envs.make_parallel("mcgd/Spread-v0")
    joint_obs, _ = joint.reset(seed=4)
    parallel_obs, _ = parallel.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(25):
        action = rng.uniform(-1, 1, 6).astype(np.float32)
        joint_obs, reward, terminated, truncated, info = joint.step(action)
        parallel_obs, rewards, *_ = parallel.step(
            {"agent_0": action[0:2], "agent_1": action[2:4], "agent_2": action[4:6]}
        )
        for agent in parallel.possible_agents:
            np.testing.assert_array_equal(joint_obs[agent], parallel_obs[agent])
        assert reward == pytest.approx(np.mean(list(rewards.values())))
    assert truncated and not terminated


def test_joint_action_of_the_wrong_shape_is_a_clear_error():
    env = gymnasium.make("mcgd/Spread-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(mcgd_envs.InvalidActionError, match=r"expected \(6,\)"):
        env.step(np.zeros(4, np.float32))


def test_joint_spaces_concatenate_the_agents():
    env = gymnasium.make("mcgd/Ant-4x2-v0")
    assert env.action_space.shape == (8,)
    assert set(env.observation_space.spaces) == {f"agent_{i}" for i in range(4)}
