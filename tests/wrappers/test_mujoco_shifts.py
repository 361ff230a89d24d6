"""Shifts in multi-agent MuJoCo: a dropped agent's joints (``unit="agent"``) or a dropped joint
(``unit="joint"``, the default) get no actuator force, and shifted attributes lie in their
ranges and change how far the robot runs."""

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.wrappers import TABLE5_RANGES, AgentDropout, AttributeShift

# Actuators of the first agent of each task, from MaMuJoCo's partitions (REFERENCE.md §2).
FIRST_AGENT_ACTUATORS = {"mcgd/HalfCheetah-2x3-v0": [0, 1, 2], "mcgd/Ant-2x4-v0": [2, 3, 4, 5]}


def dofs_of(model, actuators):
    return [model.jnt_dofadr[model.actuator_trnid[a, 0]] for a in actuators]


def random_actions(env, rng):
    return {
        agent: rng.uniform(-1, 1, env.action_space(agent).shape).astype(np.float32)
        for agent in env.agents
    }


@pytest.mark.parametrize("env_id", list(FIRST_AGENT_ACTUATORS))
def test_dropped_agent_joints_receive_zero_actuator_force(env_id):
    env = AgentDropout(mcgd_envs.make_parallel(env_id), agent="agent_0", unit="agent")
    env.reset(seed=0)
    world = env.unwrapped
    dropped, others = dofs_of(world.model, FIRST_AGENT_ACTUATORS[env_id]), []
    for _ in range(50):
        env.step(
            {agent: np.ones(env.action_space(agent).shape, np.float32) for agent in env.agents}
        )
        assert np.array_equal(world.data.qfrc_actuator[dropped], np.zeros(len(dropped)))
        others.append(np.abs(np.delete(world.data.qfrc_actuator, dropped)).sum())
    assert min(others[1:]) > 0  # the other agent's joints are driven


def test_dropped_agent_actions_do_not_change_the_trajectory():
    def trajectory(agent_0_actions):
        env = mcgd_envs.make_parallel(
            "mcgd/HalfCheetah-2x3-Dropout-v0", shift_options={"agent": "agent_0", "unit": "agent"}
        )
        env.reset(seed=5)
        rng = np.random.default_rng(1)
        states = []
        for step in range(100):
            actions = random_actions(env, rng)
            actions["agent_0"] = agent_0_actions(step)
            env.step(actions)
            states.append(env.state().copy())
        return np.array(states)

    still = trajectory(lambda step: np.zeros(3, np.float32))
    flailing = trajectory(lambda step: np.full(3, (-1.0) ** step, np.float32))
    np.testing.assert_array_equal(still, flailing)


def test_mujoco_attribute_draws_lie_in_table5_ranges():
    env = mcgd_envs.make_parallel("mcgd/Ant-4x2-AttributeShift-v0", info_format="nested")
    for seed in range(40):
        attributes = env.reset(seed=seed)[1]["agent_0"]["attributes"]
        for name, (low, high) in TABLE5_RANGES.items():
            if name in attributes:
                assert ((low <= attributes[name]) & (attributes[name] <= high)).all(), name


GAIT_PERIOD = 12
GAIT_PHASES = np.array([1.45, 4.09, 1.66, 5.42, 1.70, 4.23])
"""An open-loop sine gait (one phase per joint) that runs the standard cheetah ~18 m in 300
steps, found by a small random search."""


def cheetah_distance(**ranges) -> float:
    """Distance the cheetah's root covers in 300 steps of the fixed gait."""
    env = AttributeShift(
        mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0"),
        ranges={name: (value, value) for name, value in ranges.items()},
    )
    env.reset(seed=0)
    start = env.unwrapped.data.qpos[0]
    for step in range(300):
        gait = np.sin(2 * np.pi * step / GAIT_PERIOD + GAIT_PHASES).astype(np.float32)
        env.step({"agent_0": gait[:3], "agent_1": gait[3:]})
    return env.unwrapped.data.qpos[0] - start


def test_heavier_or_weaker_cheetah_covers_less_distance():
    standard = cheetah_distance(power=1.0, density=1.0)
    assert standard > 10.0
    assert cheetah_distance(power=0.8) < 0.8 * standard
    assert cheetah_distance(density=1.25) < 0.8 * standard


def test_vector_attribute_shift_matches_single_envs():
    options = {"ranges": {"power": (0.8, 1.2), "friction": (0.625, 1.375)}}
    vector = mcgd_envs.vector_env(
        "mcgd/HalfCheetah-2x3-AttributeShift-v0", 2, seed=3, shift_options=options
    )
    vector.reset(seed=3)
    for b in range(2):
        single = mcgd_envs.make_parallel(
            "mcgd/HalfCheetah-2x3-AttributeShift-v0", info_format="nested", shift_options=options
        )
        attributes = single.reset(seed=3 + b)[1]["agent_0"]["attributes"]
        for name in ("power", "friction"):
            np.testing.assert_array_equal(vector.attributes[name][b], attributes[name])


@pytest.mark.parametrize(
    "make",
    [
        lambda: mcgd_envs.make_parallel("mcgd/Ant-4x2-Dropout-v0", info_format="nested"),
        lambda: mcgd_envs.make_parallel(
            "mcgd/HalfCheetah-2x3-AttributeShift-v0", info_format="nested"
        ),
    ],
)
def test_shifts_do_not_accumulate_across_episodes(make):
    env = make()
    for seed in range(6):
        infos = env.reset(seed=seed)[1]
        report, attributes = infos["agent_0"]["shift"], infos["agent_0"]["attributes"]
        if report["name"] == "dropout":
            assert (attributes["joint_power"] == 0).sum() == 1
            np.testing.assert_array_equal(attributes["power"], np.ones(4))
        else:
            (low, high) = TABLE5_RANGES["power"]
            assert ((low <= attributes["power"]) & (attributes["power"] <= high)).all()


@pytest.mark.parametrize(("unit", "attribute"), [("agent", "power"), ("joint", "joint_power")])
def test_vector_dropout_keeps_one_dropped_unit_per_world_across_episodes(unit, attribute):
    env = mcgd_envs.vector_env(
        "mcgd/HalfCheetah-2x3-Dropout-v0", 2, seed=0, shift_options={"unit": unit}
    )
    env.reset(seed=0)
    episodes_ended = 0
    for _ in range(3 * 1000):  # three 1000-step episodes per world
        _, _, terminated, truncated, _ = env.step(np.zeros((2, 2, 3)))
        episodes_ended += int((terminated | truncated).sum())
        assert ((env.attributes[attribute] == 0).reshape(2, -1).sum(axis=1) == 1).all()
    assert episodes_ended == 6
