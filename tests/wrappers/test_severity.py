"""Every shift at graded severity: 0 is the standard world and 1 today's shifted world, step by
step, on every task and face; the attribute values move away from the standard ones as the
severity grows; a dropout of severity k silences exactly k units."""

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.registration import BASE_TASKS
from mcgd_envs.wrappers.rules import ATTRIBUTE_FLOORS, AttributeShiftRule, DropoutRule

BASE_IDS = [task.env_id for task in BASE_TASKS]
STEPS = 30
WORLDS = 3


def vector_trajectory(env_id: str, **shift) -> list[np.ndarray]:
    """Observations and rewards of ``WORLDS`` worlds over ``STEPS`` steps of seeded random
    actions (the batched face)."""
    env = mcgd_envs.vector_env(env_id, WORLDS, seed=3, **shift)
    observations, _ = env.reset(seed=3)
    shape = (STEPS, WORLDS, len(env.possible_agents), env.act_dim)
    actions = np.random.default_rng(0).uniform(-1, 1, shape)
    record = [observations]
    for step_actions in actions:
        observations, rewards, *_ = env.step(step_actions.astype(np.float32))
        record += [observations, rewards]
    return record


def parallel_trajectory(env_id: str, **shift) -> list[np.ndarray]:
    """The same for one PettingZoo parallel env (the dict face)."""
    env = mcgd_envs.make_parallel(env_id, **shift)
    observations, _ = env.reset(seed=5)
    rng = np.random.default_rng(1)
    record = [np.stack([observations[a] for a in env.agents])]
    for _ in range(STEPS):
        if not env.agents:
            break
        actions = {
            a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents
        }
        observations, rewards, *_ = env.step(actions)
        record += [
            np.stack([observations[a] for a in observations]),
            np.array(list(rewards.values())),
        ]
    return record


def assert_same(first: list[np.ndarray], second: list[np.ndarray]) -> None:
    assert len(first) == len(second)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a, b)


def assert_differ(first: list[np.ndarray], second: list[np.ndarray]) -> None:
    assert any(not np.array_equal(a, b) for a, b in zip(first, second))


@pytest.mark.parametrize("trajectory", [vector_trajectory, parallel_trajectory])
@pytest.mark.parametrize("shift", ["attribute", "dropout"])
@pytest.mark.parametrize("env_id", BASE_IDS)
def test_severity_0_is_the_standard_world_and_1_todays_shift(env_id, shift, trajectory):
    standard = trajectory(env_id)
    shifted = trajectory(env_id, shift=shift)
    assert_differ(standard, shifted)  # the shift does something on this task
    assert_same(trajectory(env_id, shift=shift, shift_options={"severity": 0.0}), standard)
    assert_same(trajectory(env_id, shift=shift, shift_options={"severity": 1.0}), shifted)


@pytest.mark.parametrize(
    ("attributes", "names"),
    [
        ({"speed": np.array([0.9, 0.85, 0.95])}, ("speed",)),
        (
            {"power": np.ones(2), "density": np.array(1.0), "friction": np.array(1.0)},
            ("power", "density", "friction"),
        ),
    ],
)
def test_attribute_values_move_away_from_the_standard_as_severity_grows(attributes, names):
    agents = [f"agent_{i}" for i in range(len(next(iter(attributes.values()))) or 1)]
    distances = []
    for severity in (0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 4.0):
        rule = AttributeShiftRule(agents="all", severity=severity)
        plan = rule.plan(np.random.default_rng(9), attributes, agents)
        values = {name: plan.values.get(name, attributes[name]) for name in names}
        for name in names:
            assert np.all(values[name] >= ATTRIBUTE_FLOORS[name])
        distances.append([np.abs(values[n] - attributes[n]).sum() for n in names])
    distances = np.array(distances)  # (severities, attributes)
    assert np.all(distances[0] == 0) and np.all(distances[-1] > distances[3])
    assert np.all(np.diff(distances, axis=0) >= 0)


def test_between_0_and_1_a_value_lies_on_the_line_to_todays_draw():
    attributes = {"speed": np.array([0.9, 0.85, 0.95])}
    agents = ["a", "b", "c"]
    today = AttributeShiftRule(agents="all").plan(np.random.default_rng(4), attributes, agents)
    half = AttributeShiftRule(agents="all", severity=0.5).plan(
        np.random.default_rng(4), attributes, agents
    )
    expected = 0.5 * attributes["speed"] + 0.5 * today.values["speed"]
    np.testing.assert_allclose(half.values["speed"], expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("severity", [1, 2])
def test_a_dropout_of_severity_k_silences_exactly_k_mpe_agents(severity):
    env = mcgd_envs.make_parallel(
        "mcgd/Spread-v0", shift="dropout", shift_options={"severity": float(severity)}
    )
    env.reset(seed=2)
    assert int((env.unwrapped.attributes["speed"] == 0).sum()) == severity
    silent = [a for a, speed in zip(env.agents, env.unwrapped.attributes["speed"]) if speed == 0]
    observations, _ = env.reset(seed=2)  # the same draw again
    start = {a: observations[a][2:4].copy() for a in silent}  # own position
    rng = np.random.default_rng(0)
    for _ in range(10):
        observations, *_ = env.step(
            {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
        )
    for agent in silent:
        np.testing.assert_array_equal(observations[agent][2:4], start[agent])


@pytest.mark.parametrize(("env_id", "severity"), [("mcgd/Ant-4x2-v0", 3), ("mcgd/Ant-2x4-v0", 7)])
def test_a_dropout_of_severity_k_zeroes_exactly_k_mujoco_joints(env_id, severity):
    env = mcgd_envs.make_parallel(
        env_id, info_format="nested", shift="dropout", shift_options={"severity": severity}
    )
    _, infos = env.reset(seed=0)
    power = env.unwrapped.attributes["joint_power"]
    assert int((power == 0).sum()) == severity and power.size == 8
    report = infos[env.agents[0]]["shift"]
    assert len(report["dropout_joints"]) == severity


def test_a_dropout_below_severity_1_drops_one_unit_later_in_the_episode():
    rule = DropoutRule(severity=0.25)
    rule.check(["speed"], max_cycles=25)
    plan = rule.plan(np.random.default_rng(0), {"speed": np.ones(3)}, ["a", "b", "c"])
    assert plan.step == round(0.75 * 25) and int((plan.values["speed"] == 0).sum()) == 1


@pytest.mark.parametrize(
    ("rule", "options", "message"),
    [
        ("dropout", {"severity": float("inf")}, "severity of the dropout must be a number >= 0"),
        ("dropout", {"severity": -1.0}, "severity of the dropout must be a number >= 0"),
        ("dropout", {"severity": 0.5, "dropout_step": 3}, "leave dropout_step at 0"),
        ("dropout", {"severity": 2.0, "agent": "agent_0"}, "leave agent unset"),
        ("attribute", {"severity": 4.5}, r"a number in \[0, 4\]"),
        ("attribute", {"severity": "high"}, r"a number in \[0, 4\]"),
    ],
)
def test_a_bad_severity_is_refused_with_the_fix(rule, options, message):
    with pytest.raises(ValueError, match=message):
        mcgd_envs.make_parallel("mcgd/Spread-v0", shift=rule, shift_options=options)


def test_more_dropped_agents_than_all_but_one_is_refused():
    env = mcgd_envs.make_parallel("mcgd/Spread-v0", shift="dropout", shift_options={"severity": 3})
    with pytest.raises(ValueError, match=r"this world has 3: at most 2 \(all but one\) may drop"):
        env.reset(seed=0)


@pytest.mark.parametrize(
    ("env_id", "severity", "agents", "joints"),
    [("mcgd/Spread-v0", 2, 2, None), ("mcgd/Ant-4x2-v0", 3, None, 3), ("mcgd/Ant-4x2-v0", 1, 1, 1)],
)
def test_flat_infos_mark_every_dropped_unit_at_reset_and_every_step(
    env_id, severity, agents, joints
):
    env = mcgd_envs.make_parallel(
        env_id, shift="dropout", shift_options={"severity": severity}, info_format="flat"
    )
    _, infos = env.reset(seed=1)
    keys = sorted(infos["agent_0"])
    for _ in range(3):
        _, _, _, _, infos = env.step(
            {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}
        )
        assert sorted(infos["agent_0"]) == keys
    flat = infos["agent_0"]
    if joints is None:
        assert int(flat["shift/dropout_agents"].sum()) == agents
        dropped = np.flatnonzero(flat["shift/dropout_agents"])
        assert np.all(env.unwrapped.attributes["speed"][dropped] == 0)
    else:
        mask = flat["shift/dropout_joints"]
        assert int(mask.sum()) == joints
        assert np.array_equal(env.unwrapped.attributes["joint_power"] == 0, mask)
        assert np.array_equal(flat["shift/dropout_agents"], mask.any(axis=1))


def test_the_standard_world_marks_nothing_dropped():
    env = mcgd_envs.make_parallel("mcgd/Ant-2x4-v0", info_format="flat")
    _, infos = env.reset(seed=0)
    assert not infos["agent_0"]["shift/dropout_agents"].any()
    assert infos["agent_0"]["shift/dropout_joints"].shape == (2, 4)


def test_the_wrappers_take_the_severity_as_the_ids_do():
    from mcgd_envs.wrappers import AgentDropout, AttributeShift

    by_id = parallel_trajectory("mcgd/Tag-v0", shift="dropout", shift_options={"severity": 2})
    env = AgentDropout(mcgd_envs.make_parallel("mcgd/Tag-v0"), severity=2)
    assert env.rule.severity == 2.0
    wrapped = mcgd_envs.make_parallel("mcgd/Tag-v0")
    assert AttributeShift(wrapped, severity=0.5).rule.severity == 0.5
    assert_differ(by_id, parallel_trajectory("mcgd/Tag-v0", shift="dropout"))


@pytest.mark.parametrize("face", ["parallel", "vector"])
def test_a_fraction_above_1_drops_one_more_unit_late(face):
    options = {"shift": "dropout", "shift_options": {"severity": 1.5}}
    if face == "parallel":
        env = mcgd_envs.make_parallel("mcgd/Spread-v0", info_format="nested", **options)
        _, infos = env.reset(seed=4)
        speeds = lambda: env.unwrapped.attributes["speed"]  # noqa: E731
        report = infos["agent_0"]["shift"]
        step = lambda: env.step({a: np.zeros(2, np.float32) for a in env.agents})  # noqa: E731
    else:
        env = mcgd_envs.vector_env("mcgd/Spread-v0", 1, seed=4, **options)
        _, infos = env.reset(seed=4)
        speeds = lambda: env.attributes["speed"][0]  # noqa: E731
        report = infos["shift"][0]
        step = lambda: env.step(np.zeros((1, 3, 2), np.float32))  # noqa: E731
    assert report["dropout_step"] == 0 and report["late_dropout_step"] == round(0.5 * 25) == 12
    first, second = (env_agents := report["dropout_agents"])[0], env_agents[1]
    assert first != second
    zero_counts = []
    for _ in range(20):
        zero_counts.append(int((speeds() == 0).sum()))
        step()
    assert zero_counts == [1] * 12 + [2] * 8  # the second agent stops from step 12 on
