"""Actions: validation errors name the problem (a missing agent, a value that is not a real
number included); out-of-range values are clipped; the partition routes each agent's action to
its own actuators."""

from __future__ import annotations

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.actions import InvalidActionError

from .helpers import AGENT_ACTUATORS, random_actions, stacked

HALFCHEETAH = "mcgd/HalfCheetah-2x3-v0"


def fresh(env_id=HALFCHEETAH, seed=0):
    env = mcgd_envs.make_parallel(env_id)
    env.reset(seed=seed)
    return env


def test_wrong_shape_is_rejected():
    env = fresh()
    with pytest.raises(InvalidActionError, match=r"'agent_0' has shape \(2,\), expected \(3,\)"):
        env.step({"agent_0": np.zeros(2, np.float32), "agent_1": np.zeros(3, np.float32)})


def test_non_finite_values_are_rejected():
    env = fresh()
    with pytest.raises(InvalidActionError, match="NaN or inf"):
        env.step({"agent_0": np.array([0.0, np.nan, 0.0]), "agent_1": np.zeros(3)})


def test_unknown_agent_is_rejected():
    env = fresh()
    with pytest.raises(InvalidActionError, match=r"unknown agent name\(s\) \['agent_7'\]"):
        env.step({"agent_7": np.zeros(3)})


def test_out_of_range_actions_are_clipped_to_the_bounds():
    clipped, bounded = fresh(), fresh()
    actions = {"agent_0": np.array([5.0, -3.0, 0.5]), "agent_1": np.array([1.5, 0.0, -9.0])}
    result = clipped.step(actions)
    expected = bounded.step({name: np.clip(a, -1, 1) for name, a in actions.items()})
    np.testing.assert_array_equal(clipped.data.ctrl, [1.0, -1.0, 0.5, 1.0, 0.0, -1.0])
    np.testing.assert_array_equal(
        stacked(result[0], clipped.possible_agents), stacked(expected[0], bounded.possible_agents)
    )
    assert result[1] == expected[1]


@pytest.mark.parametrize("actions", [{"agent_1": np.zeros(3)}, {}])
def test_a_missing_agent_is_rejected_and_nothing_moves(actions):
    env = fresh()
    before = env.state()
    with pytest.raises(InvalidActionError, match=r"no action for agent\(s\) \['agent_0'"):
        env.step(actions)
    np.testing.assert_array_equal(env.state(), before)


@pytest.mark.parametrize(
    "value",
    [
        np.array(["0.5", "0.1", "0.2"]),
        np.array([True, False, True]),
        np.array([0.5j, 0.1, 0.2]),
        ["0.5", 0.1, 0.2],
        np.array([None, 0.1, 0.2], dtype=object),
    ],
    ids=["strings", "booleans", "complex", "a list with a string", "objects"],
)
def test_values_that_are_not_real_numbers_are_rejected(value):
    env = fresh()
    with pytest.raises(InvalidActionError, match="of real numbers, got"):
        env.step({"agent_0": value, "agent_1": np.zeros(3)})


@pytest.mark.parametrize("env_id", list(AGENT_ACTUATORS))
def test_each_agent_drives_its_own_actuators(env_id):
    env = fresh(env_id)
    agent_actuators = np.array(AGENT_ACTUATORS[env_id])
    values = np.linspace(-0.9, 0.9, agent_actuators.size).reshape(agent_actuators.shape)
    env.step(dict(zip(env.agents, values)))
    np.testing.assert_array_equal(env.data.ctrl[agent_actuators], values)


def test_stepping_without_a_running_episode_is_an_error():
    env = mcgd_envs.make_parallel(HALFCHEETAH)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step({})
    env = fresh("mcgd/Ant-2x4-v0")
    env.data.qpos[2] = 1.5  # unhealthy: the episode terminates on this step
    env.step(random_actions(env, np.random.default_rng(1)))
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(random_actions(env, np.random.default_rng(0)))


@pytest.mark.parametrize("env_id", list(AGENT_ACTUATORS))
def test_agent_actuators_reports_the_partition(env_id):
    env = mcgd_envs.make_parallel(env_id)
    np.testing.assert_array_equal(env.agent_actuators, AGENT_ACTUATORS[env_id])


@pytest.mark.parametrize(
    "convert",
    [
        lambda action: action.astype(np.float64),
        lambda action: action.tolist(),  # plain lists take the checked path
        lambda action: np.round(action).astype(np.int64),
    ],
)
def test_other_array_types_step_like_float32_arrays_of_the_same_values(convert):
    converted, reference = fresh(), fresh()
    actions = {
        name: convert(a) for name, a in random_actions(reference, np.random.default_rng(3)).items()
    }
    result = converted.step(actions)
    expected = reference.step({name: np.asarray(a, np.float32) for name, a in actions.items()})
    np.testing.assert_array_equal(converted.data.ctrl, reference.data.ctrl)
    np.testing.assert_array_equal(converted.state(), reference.state())
    assert result[1] == expected[1]


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (np.zeros((3, 1)), r"'agent_1' has shape \(3, 1\), expected \(3,\)"),
        (np.array([0.0, np.inf, 0.0]), "NaN or inf"),
        (np.array([np.inf, -np.inf, 0.0]), "NaN or inf"),
        (np.float32(0.5), r"'agent_1' has shape \(\), expected \(3,\)"),
    ],
)
def test_bad_actions_are_rejected_before_anything_moves(bad, message):
    env = fresh()
    state = env.state()
    with pytest.raises(InvalidActionError, match=message):
        env.step({"agent_0": np.zeros(3, np.float32), "agent_1": bad})
    np.testing.assert_array_equal(env.state(), state)
