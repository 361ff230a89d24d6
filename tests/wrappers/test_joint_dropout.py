"""One-joint dropout in MuJoCo (the paper's unit there): one actuated joint, drawn uniformly
every episode, gets no actuator force while every other joint, its agent's included, acts."""

from __future__ import annotations

import collections

import mujoco
import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.wrappers import AgentDropout

MUJOCO_DROPOUT_IDS = [
    "mcgd/HalfCheetah-2x3-Dropout-v0",
    "mcgd/Ant-2x4-Dropout-v0",
    "mcgd/Ant-4x2-Dropout-v0",
]


def dropped_actuator(env, report: dict) -> int:
    world = env.unwrapped
    agent = world.possible_agents.index(report["dropout_agent"])
    joint = world.agent_joints[report["dropout_agent"]].index(report["dropout_joint"])
    return int(world.agent_actuators[agent, joint])


@pytest.mark.parametrize("env_id", MUJOCO_DROPOUT_IDS)
def test_the_dropped_joint_gets_no_force_and_every_other_joint_acts(env_id) -> None:
    env = mcgd_envs.make_parallel(env_id, info_format="nested")
    report = env.reset(seed=1)[1]["agent_0"]["shift"]
    world = env.unwrapped
    actuator = dropped_actuator(env, report)
    joint_of = world.model.actuator_trnid[:, 0]
    dofs = world.model.jnt_dofadr[joint_of]
    for _ in range(30):
        env.step({agent: np.ones(env.action_space(agent).shape) for agent in env.agents})
        forces = world.data.qfrc_actuator[dofs]
        assert forces[actuator] == 0.0
        assert (np.delete(forces, actuator) != 0.0).all()
    assert world.model.actuator_gear[actuator, 0] == 0.0
    assert (
        mujoco.mj_id2name(world.model, mujoco.mjtObj.mjOBJ_JOINT, joint_of[actuator])
        == (report["dropout_joint"])
    )


@pytest.mark.parametrize("env_id", MUJOCO_DROPOUT_IDS)
def test_infos_name_the_joint_its_agent_and_the_step(env_id) -> None:
    env = mcgd_envs.make_parallel(env_id, info_format="nested")
    _, infos = env.reset(seed=0)
    report = infos["agent_0"]["shift"]
    assert report["name"] == "dropout" and report["dropout_step"] == 0
    assert report["dropout_joint"] in env.unwrapped.agent_joints[report["dropout_agent"]]
    joint_power = infos["agent_0"]["attributes"]["joint_power"]
    assert (joint_power == 0).sum() == 1
    np.testing.assert_array_equal(infos["agent_0"]["attributes"]["power"], 1.0)


def test_every_joint_is_drawn_about_equally_often() -> None:
    env = mcgd_envs.make_parallel("mcgd/Ant-4x2-Dropout-v0", info_format="nested")
    counts = collections.Counter(
        env.reset(seed=seed)[1]["agent_0"]["shift"]["dropout_joint"] for seed in range(800)
    )
    assert len(counts) == 8  # 4 agents x 2 joints
    assert min(counts.values()) > 800 / 8 * 0.7 and max(counts.values()) < 800 / 8 * 1.3


def test_a_given_agent_loses_one_of_its_own_joints() -> None:
    env = mcgd_envs.make_parallel(
        "mcgd/HalfCheetah-2x3-Dropout-v0", info_format="nested", shift_options={"agent": "agent_1"}
    )
    joints = {env.reset(seed=seed)[1]["agent_1"]["shift"]["dropout_joint"] for seed in range(60)}
    assert joints == set(env.unwrapped.agent_joints["agent_1"])


def test_unit_agent_keeps_the_whole_agent_dropout() -> None:
    env = mcgd_envs.make_parallel(
        "mcgd/Ant-2x4-Dropout-v0", info_format="nested", shift_options={"unit": "agent"}
    )
    _, infos = env.reset(seed=0)
    assert "dropout_joint" not in infos["agent_0"]["shift"]
    assert (infos["agent_0"]["attributes"]["power"] == 0).sum() == 1
    np.testing.assert_array_equal(infos["agent_0"]["attributes"]["joint_power"], 1.0)


def test_mpe_has_no_joints_to_drop() -> None:
    with pytest.raises(ValueError, match="unit='joint' drops one MuJoCo joint.*use unit='agent'"):
        mcgd_envs.make_parallel("mcgd/Spread-Dropout-v0", shift_options={"unit": "joint"})
    with pytest.raises(ValueError, match="unit='joint'"):
        AgentDropout(mcgd_envs.make_parallel("mcgd/Tag-v0"), unit="joint")


def test_mpe_dropout_drops_an_agent_by_default() -> None:
    env = mcgd_envs.make_parallel("mcgd/World-Dropout-v0", info_format="nested")
    infos = env.reset(seed=0)[1][env.possible_agents[0]]
    assert (infos["attributes"]["speed"] == 0).sum() == 1


def test_an_unknown_unit_is_named() -> None:
    with pytest.raises(ValueError, match=r"unit must be one of \('agent', 'joint'\)"):
        mcgd_envs.make_parallel("mcgd/Ant-2x4-Dropout-v0", shift_options={"unit": "leg"})


@pytest.mark.parametrize("env_id", ["mcgd/HalfCheetah-2x3-Dropout-v0", "mcgd/Ant-4x2-Dropout-v0"])
def test_vector_worlds_drop_the_joints_their_parallel_twins_drop(env_id) -> None:
    vector = mcgd_envs.vector_env(env_id, 3, seed=7, shift_options={"dropout_step": (2, 9)})
    _, infos = vector.reset()
    rng = np.random.default_rng(0)
    for world in range(3):
        twin = mcgd_envs.make_parallel(
            env_id, info_format="nested", shift_options={"dropout_step": (2, 9)}
        )
        assert twin.reset(seed=7 + world)[1]["agent_0"]["shift"] == infos["shift"][world]
    shape = (12, 3, len(vector.possible_agents), vector.act_dim)
    actions = rng.uniform(-1, 1, shape).astype(np.float32)
    vector_obs = [vector.step(step)[0] for step in actions]
    for world in range(3):
        twin = mcgd_envs.make_parallel(
            env_id, info_format="nested", shift_options={"dropout_step": (2, 9)}
        )
        twin.reset(seed=7 + world)
        for step, expected in zip(actions, vector_obs):
            observations = twin.step(dict(zip(twin.agents, step[world])))[0]
            np.testing.assert_array_equal(
                np.stack(list(observations.values())).astype(np.float32), expected[world]
            )
