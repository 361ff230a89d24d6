"""Observation, state and action index maps: MaMuJoCo's layouts, computed from the joint graphs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mcgd_envs.mamujoco.index_maps import (
    PhysicsLayout,
    build_index_maps,
    joints_by_distance,
    state_index,
)
from mcgd_envs.mamujoco.tasks import ANT_2X4, ANT_4X2, HALFCHEETAH_2X3

HALFCHEETAH_LAYOUT = PhysicsLayout(nq=9, nv=9, nbody=8, contact_forces=False)
ANT_LAYOUT = PhysicsLayout(nq=15, nv=14, nbody=14, contact_forces=True)


def test_halfcheetah_agent_0_observes_the_documented_state_entries():
    maps = build_index_maps(HALFCHEETAH_2X3, HALFCHEETAH_LAYOUT, num_actuators=6)
    physics = np.arange(HALFCHEETAH_LAYOUT.size, dtype=np.float64) * 10.0
    state = physics[maps.state]
    # REFERENCE.md section 2: agent_0 obs = state[[4, 13, 3, 12, 2, 11, 5, 0, 1, 8, 9, 10]]
    expected = state[[4, 13, 3, 12, 2, 11, 5, 0, 1, 8, 9, 10]]
    np.testing.assert_array_equal(physics[maps.observation[0]], expected)


@pytest.mark.parametrize(
    ("task", "layout", "obs_dim", "state_dim"),
    [
        (HALFCHEETAH_2X3, HALFCHEETAH_LAYOUT, 12, 17),
        (ANT_2X4, ANT_LAYOUT, 63, 105),
        (ANT_4X2, ANT_LAYOUT, 42, 105),
    ],
)
def test_observation_and_state_sizes_match_mamujoco(task, layout, obs_dim, state_dim):
    maps = build_index_maps(task, layout, num_actuators=len(task.robot.joints))
    assert maps.observation.shape == (task.num_agents, obs_dim)
    assert maps.state.shape == (state_dim,)


def test_state_skips_root_position_and_world_contact_forces():
    halfcheetah = state_index(HALFCHEETAH_2X3, HALFCHEETAH_LAYOUT)
    np.testing.assert_array_equal(halfcheetah, np.arange(1, 18))
    ant = state_index(ANT_2X4, ANT_LAYOUT)
    np.testing.assert_array_equal(ant[:27], np.arange(2, 29))  # qpos[2:], qvel
    np.testing.assert_array_equal(ant[27:], np.arange(29 + 6, 29 + 6 * 14))  # bodies 1..13


@pytest.mark.parametrize(
    ("task", "actuators"),
    [
        (HALFCHEETAH_2X3, [[0, 1, 2], [3, 4, 5]]),
        (ANT_2X4, [[2, 3, 4, 5], [6, 7, 0, 1]]),
        (ANT_4X2, [[2, 3], [4, 5], [6, 7], [0, 1]]),
    ],
)
def test_agents_drive_the_actuators_of_the_reference_partition(task, actuators):
    maps = build_index_maps(task, ANT_LAYOUT, num_actuators=len(task.robot.joints))
    np.testing.assert_array_equal(maps.actuators, actuators)
    agent_actions = np.arange(maps.actuators.size, dtype=np.float64)
    ctrl = agent_actions[maps.ctrl_order]
    np.testing.assert_array_equal(ctrl[maps.actuators.reshape(-1)], agent_actions)


def test_ant_hips_neighbour_through_the_torso_hyperedge():
    assert joints_by_distance(ANT_4X2, agent=0, depth=1) == [
        ["ankle1", "hip1"],
        ["hip2", "hip3", "hip4"],
    ]
    assert joints_by_distance(ANT_2X4, agent=1, depth=1) == [
        ["ankle3", "ankle4", "hip3", "hip4"],
        ["hip1", "hip2"],
    ]


def test_each_body_contact_force_is_observed_once_per_agent():
    maps = build_index_maps(ANT_2X4, ANT_LAYOUT, num_actuators=8)
    for index in maps.observation:
        assert len(set(index.tolist())) == len(index)
    # agent_0's legs touch the torso and 6 leg bodies: 7 bodies x 6 values
    contact = maps.observation[0][maps.observation[0] >= ANT_LAYOUT.joint_state_size]
    assert len(contact) == 7 * 6


def test_partition_that_misses_an_actuator_is_rejected():
    broken = dataclasses.replace(
        HALFCHEETAH_2X3, partition=(("bthigh", "bshin"), ("fthigh", "fshin"))
    )
    with pytest.raises(ValueError, match="every actuator needs exactly one agent"):
        build_index_maps(broken, HALFCHEETAH_LAYOUT, num_actuators=6)


def test_unequal_action_sizes_are_rejected():
    uneven = dataclasses.replace(
        HALFCHEETAH_2X3, partition=(("bthigh",), ("bshin", "bfoot", "fthigh", "fshin", "ffoot"))
    )
    with pytest.raises(ValueError, match=r"agents drive \[1, 5\] joints"):
        build_index_maps(uneven, HALFCHEETAH_LAYOUT, num_actuators=6)


def test_unequal_observation_sizes_are_rejected():
    uneven = dataclasses.replace(  # 13 and 14 observed values
        HALFCHEETAH_2X3, partition=(("bthigh", "fthigh", "bfoot"), ("bshin", "fshin", "ffoot"))
    )
    with pytest.raises(ValueError, match="observe the same number"):
        build_index_maps(uneven, HALFCHEETAH_LAYOUT, num_actuators=6)
