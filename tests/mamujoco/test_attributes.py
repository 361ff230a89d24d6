"""Physical attributes: multipliers of the model's own values, applied from stored base values."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.mamujoco.models import load_model

from .helpers import AGENT_ACTUATORS, ENV_IDS, random_actions


def base_model(env):
    return load_model(env.task.robot.xml_file)


def test_standard_attributes_are_all_one():
    env = mcgd_envs.make_parallel("mcgd/Ant-4x2-v0")
    attributes = env.attributes
    assert set(attributes) == {"power", "joint_power", "density", "friction"}
    np.testing.assert_array_equal(attributes["power"], np.ones(4))
    np.testing.assert_array_equal(attributes["joint_power"], np.ones((4, 2)))
    assert attributes["density"].shape == attributes["friction"].shape == ()
    assert attributes["density"] == attributes["friction"] == 1.0
    assert all(value.dtype == np.float64 for value in attributes.values())


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_power_scales_each_agents_actuator_gear_exactly(env_id):
    agent_actuators = AGENT_ACTUATORS[env_id]
    env = mcgd_envs.make_parallel(env_id)
    power = np.linspace(0.5, 1.5, len(agent_actuators))
    env.set_attributes(power=power)
    base = base_model(env).actuator_gear
    for agent_power, actuators in zip(power, agent_actuators):
        np.testing.assert_array_equal(
            env.model.actuator_gear[actuators, 0], base[actuators, 0] * agent_power
        )
    np.testing.assert_array_equal(env.model.actuator_gear[:, 1:], base[:, 1:])


def test_zero_power_gives_an_agent_no_actuator_force():
    env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0")
    env.reset(seed=0)
    env.set_attributes(power=[0.0, 1.0])
    env.step({agent: np.ones(3, np.float32) for agent in env.agents})
    dofs = [env.model.jnt_dofadr[env.model.actuator_trnid[a, 0]] for a in range(6)]
    np.testing.assert_array_equal(env.data.qfrc_actuator[dofs[:3]], np.zeros(3))
    assert np.all(np.abs(env.data.qfrc_actuator[dofs[3:]]) > 0)


@pytest.mark.parametrize("env_id", ENV_IDS[:2])
def test_density_scales_every_body_mass_and_inertia(env_id):
    env = mcgd_envs.make_parallel(env_id)
    env.set_attributes(density=1.25)
    base = base_model(env)
    np.testing.assert_array_equal(env.model.body_mass, base.body_mass * 1.25)
    np.testing.assert_array_equal(env.model.body_inertia, base.body_inertia * 1.25)
    # mj_setConst refreshed the derived constants: the subtree masses scale too.
    np.testing.assert_allclose(env.model.body_subtreemass, base.body_subtreemass * 1.25, rtol=1e-12)


@pytest.mark.parametrize("env_id", ENV_IDS[:2])
def test_friction_scales_every_geom_including_the_floor(env_id):
    env = mcgd_envs.make_parallel(env_id)
    env.set_attributes(friction=0.625)
    base = base_model(env)
    floor = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert floor == 0
    np.testing.assert_array_equal(env.model.geom_friction[:, 0], base.geom_friction[:, 0] * 0.625)
    np.testing.assert_array_equal(env.model.geom_friction[:, 1:], base.geom_friction[:, 1:])


def test_halfcheetah_table5_values_are_multiplier_one():
    model = base_model(mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0"))
    np.testing.assert_array_equal(model.geom_friction[:, 0], np.full(model.ngeom, 0.4))


def test_setting_attributes_never_compounds():
    env = mcgd_envs.make_parallel("mcgd/Ant-2x4-v0")
    base = base_model(env)
    for _ in range(3):
        env.set_attributes(power=[1.2, 0.8], density=1.1, friction=0.9)
    np.testing.assert_array_equal(env.model.actuator_gear[2:6, 0], base.actuator_gear[2:6, 0] * 1.2)
    np.testing.assert_array_equal(env.model.body_mass, base.body_mass * 1.1)
    env.set_attributes(power=[1.0, 1.0], density=1.0, friction=1.0)
    for field in (
        "actuator_gear",
        "body_mass",
        "body_inertia",
        "geom_friction",
        "body_subtreemass",
    ):
        np.testing.assert_array_equal(
            getattr(env.model, field), getattr(base, field), err_msg=field
        )


def test_a_subset_leaves_the_other_attributes_alone():
    env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0")
    env.set_attributes(density=0.75)
    env.set_attributes(friction=1.25)
    assert env.attributes["density"] == 0.75 and env.attributes["friction"] == 1.25
    np.testing.assert_array_equal(env.attributes["power"], [1.0, 1.0])


def test_infos_report_the_attributes_in_force_and_resets_restore_the_standard():
    env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0", info_format="nested")
    _, infos = env.reset(seed=0)
    assert infos["agent_0"]["attributes"]["density"] == 1.0
    env.set_attributes(power=[0.9, 1.1], density=1.2)
    infos = env.step(random_actions(env, np.random.default_rng(0)))[4]
    for agent in env.possible_agents:
        np.testing.assert_array_equal(infos[agent]["attributes"]["power"], [0.9, 1.1])
        assert infos[agent]["attributes"]["density"] == 1.2
    mass = env.model.body_mass.copy()
    _, infos = env.reset(seed=0)
    np.testing.assert_array_equal(infos["agent_1"]["attributes"]["power"], [1.0, 1.0])
    assert infos["agent_1"]["attributes"]["density"] == 1.0
    np.testing.assert_allclose(env.model.body_mass, mass / 1.2)


def test_heavier_cheetah_moves_differently():
    def final_state(**attributes):
        env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0")
        env.reset(seed=3)
        env.set_attributes(**attributes)
        rng = np.random.default_rng(3)
        for _ in range(20):
            env.step(random_actions(env, rng))
        return env.state()

    assert np.abs(final_state(density=1.0) - final_state(density=1.25)).max() > 1e-3
    np.testing.assert_array_equal(final_state(density=1.0), final_state())


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"power": [1.0]}, r"power must have shape \(2,\)"),
        ({"power": [1.0, -0.1]}, "power multipliers must be >= 0"),
        ({"power": [1.0, np.nan]}, "power must be finite"),
        ({"density": 0.0}, "density multipliers must be > 0"),
        ({"density": [1.0, 1.0]}, r"density must have shape \(\)"),
        ({"friction": -1.0}, "friction multipliers must be >= 0"),
        ({"friction": np.inf}, "friction must be finite"),
    ],
)
def test_invalid_attributes_are_rejected_and_change_nothing(values, message):
    env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0")
    gear = env.model.actuator_gear.copy()
    with pytest.raises(ValueError, match=message):
        env.set_attributes(**values)
    np.testing.assert_array_equal(env.model.actuator_gear, gear)
    assert env.attributes["density"] == 1.0


def test_reported_attributes_cannot_be_changed_behind_the_envs_back():
    env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0", info_format="nested")
    _, infos = env.reset(seed=0)
    with pytest.raises(ValueError, match="read-only"):
        infos["agent_0"]["attributes"]["power"][0] = 3.0
    copy = env.attributes
    copy["power"][0] = 3.0  # the property hands out copies
    np.testing.assert_array_equal(env.attributes["power"], [1.0, 1.0])
