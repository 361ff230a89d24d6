"""The engine: controls mapped onto actuator ranges, one compiled model copied per world."""

from __future__ import annotations

import numpy as np
import pytest

import mcgd_envs.mamujoco.worlds as worlds_module
from mcgd_envs.mamujoco.models import load_model
from mcgd_envs.mamujoco.tasks import ANT_2X4, HALFCHEETAH_2X3
from mcgd_envs.mamujoco.worlds import MujocoWorlds, ctrl_scale


@pytest.mark.parametrize("xml_file", ["half_cheetah.xml", "ant.xml"])
def test_unit_control_ranges_need_no_scaling(xml_file):
    assert ctrl_scale(load_model(xml_file)) is None


@pytest.fixture
def worlds_with_other_control_ranges(monkeypatch):
    """One HalfCheetah world whose actuators have control ranges other than ``[-1, 1]``."""

    def model_with_ranges(xml_file):
        model = load_model(xml_file)
        model.actuator_ctrlrange[:] = [[0.0, 2.0], [-3.0, 1.0], [-1, 1], [-1, 1], [-1, 1], [5, 6]]
        return model

    monkeypatch.setattr(worlds_module, "load_model", model_with_ranges)
    worlds = MujocoWorlds(HALFCHEETAH_2X3, 1)
    worlds.reset([0], [np.random.default_rng(0)])
    return worlds


def test_actions_are_mapped_onto_other_control_ranges(worlds_with_other_control_ranges):
    worlds = worlds_with_other_control_ranges
    worlds.step(np.array([[[-1.0, 1.0, 0.5], [0.0, 0.0, 0.0]]]))
    np.testing.assert_array_equal(worlds.datas[0].ctrl, [0.0, 1.0, 0.5, 0.0, 0.0, 5.5])


def test_each_world_owns_a_model_copied_from_one_compile():
    worlds = MujocoWorlds(ANT_2X4, 3)
    assert len({id(model) for model in worlds.models}) == 3
    worlds.models[1].geom_friction[0, 0] = 7.0
    assert worlds.models[0].geom_friction[0, 0] == worlds.models[2].geom_friction[0, 0] == 1.0
    assert load_model("ant.xml").geom_friction[0, 0] == 1.0  # the compiled original is untouched


def test_processes_must_be_one_or_two():
    with pytest.raises(ValueError, match="processes must be 1 or 2"):
        MujocoWorlds(HALFCHEETAH_2X3, 4, processes=3)


def test_step_one_maps_actions_onto_other_control_ranges(worlds_with_other_control_ranges):
    worlds = worlds_with_other_control_ranges
    worlds.first_ctrl[:] = [-1.0, 1.0, 0.5, 0.0, 0.0, 0.0]
    worlds.step_one()
    np.testing.assert_array_equal(worlds.datas[0].ctrl, [0.0, 1.0, 0.5, 0.0, 0.0, 5.5])


@pytest.mark.parametrize("task", [HALFCHEETAH_2X3, ANT_2X4])
def test_step_one_gives_the_bits_of_a_batch_step(task):
    one, batch = MujocoWorlds(task, 1), MujocoWorlds(task, 2)
    one.reset([0], [np.random.default_rng(0)])
    batch.reset([0, 1], [np.random.default_rng(0), np.random.default_rng(1)])
    rng = np.random.default_rng(2)
    terminations = 0
    for episode_seed in range(3, 300):
        actions = rng.uniform(-1, 1, (2, task.num_agents, len(task.partition[0])))
        for slot, action in zip(one.agent_ctrl_slots, actions[0]):
            one.first_ctrl[slot] = action
        reward, ended = one.step_one()
        rewards, terminated = batch.step(actions)
        assert reward == rewards[0] and ended == terminated[0]
        np.testing.assert_array_equal(one.physics[0], batch.physics[0])
        if ended:
            terminations += 1
            one.reset([0], [np.random.default_rng(episode_seed)])
            batch.reset([0], [np.random.default_rng(episode_seed), None])
    assert terminations > 0 or task is HALFCHEETAH_2X3
