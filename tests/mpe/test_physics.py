"""The physics primitives, checked against mpe2's own (``mpe2._mpe_utils.core``), which OMAR
shares for contacts and damping, and against the velocity-first order OMAR uses."""

from __future__ import annotations

import numpy as np
import pytest
from mpe2._mpe_utils.core import Agent, Landmark, World

from mcgd_envs.mpe.physics import (
    CONTACT_FORCE,
    CONTACT_MARGIN,
    DAMPING,
    DT,
    Bodies,
    Offsets,
    advance,
)

from .kinematics import batch_first, kinematics_of, rows_of, world_last

SIZES = np.array([0.15, 0.075, 0.05, 0.2, 0.03])
COLLIDING = np.array([True, True, True, True, False])
NUM_AGENTS = 3


def bodies(max_speed: np.ndarray | None = None) -> Bodies:
    return Bodies(SIZES, COLLIDING, NUM_AGENTS, np.ones(NUM_AGENTS), max_speed)


def mpe2_world(positions: np.ndarray, velocities: np.ndarray) -> World:
    """One mpe2 world with the same entities: 3 agents, 2 landmarks (one non-colliding)."""
    world = World()
    world.agents = [Agent() for _ in range(NUM_AGENTS)]
    world.landmarks = [Landmark() for _ in range(len(SIZES) - NUM_AGENTS)]
    for index, entity in enumerate(world.entities):
        entity.size = SIZES[index]
        entity.collide = bool(COLLIDING[index])
        entity.state.p_pos = positions[index].copy()
        entity.state.p_vel = velocities[index].copy()
    return world


def crowded_positions(rng: np.random.Generator, batch: int) -> np.ndarray:
    """Entities packed into a small square so that most pairs overlap or nearly do."""
    return rng.uniform(-0.25, 0.25, (batch, len(SIZES), 2))


def test_constants_are_mpe2s():
    world = World()
    assert (DT, DAMPING, CONTACT_FORCE, CONTACT_MARGIN) == (
        world.dt,
        world.damping,
        world.contact_force,
        world.contact_margin,
    )


def test_contact_forces_equal_mpe2_get_collision_force_summed_over_pairs():
    rng = np.random.default_rng(0)
    positions = crowded_positions(rng, 16)
    ours = batch_first(bodies().contacts.forces(kinematics_of(positions)))
    overlapping = 0
    for world_index in range(len(positions)):
        world = mpe2_world(positions[world_index], np.zeros((len(SIZES), 2)))
        expected = world.apply_environment_force([None] * len(SIZES))
        for agent in range(NUM_AGENTS):
            np.testing.assert_allclose(ours[world_index, agent], expected[agent], rtol=1e-12)
        entities = world.entities
        for a in range(len(SIZES)):
            for b in range(a + 1, len(SIZES)):
                force, _ = world.get_collision_force(entities[a], entities[b])
                overlapping += force is not None and np.linalg.norm(force) > 1.0
    assert overlapping > 10


def test_only_colliding_pairs_with_an_agent_push():
    contacts = bodies().contacts
    # 3 agent-agent pairs and 3 agent-obstacle pairs; entity 4 does not collide.
    min_dist = contacts.min_dist.ravel()
    assert contacts.incidence.shape == (NUM_AGENTS, 6)
    assert np.allclose(np.sort(min_dist), np.sort([0.225, 0.2, 0.125, 0.35, 0.275, 0.25]))


def test_velocity_step_equals_mpe2_and_position_uses_the_new_velocity():
    """mpe2 moves the position with the old velocity; OMAR (and we) with the new one."""
    rng = np.random.default_rng(1)
    positions = crowded_positions(rng, 8)
    velocities = rng.normal(0, 0.5, positions.shape)
    velocities[:, NUM_AGENTS:] = 0.0
    action_force = rng.uniform(-9, 9, (8, NUM_AGENTS, 2))
    max_speed = np.array([1.0, 1.0, 1.3])
    kinematics = kinematics_of(positions, velocities)
    limits = world_last(np.tile(max_speed, (8, 1)))
    advance(kinematics, world_last(action_force), bodies(max_speed), limits, None)
    entities = len(SIZES)
    for world_index in range(8):
        state = rows_of(kinematics, world_index)
        world = mpe2_world(positions[world_index], velocities[world_index])
        for agent, speed_limit in zip(world.agents, max_speed):
            agent.max_speed = speed_limit
        forces = world.apply_environment_force([None] * entities)
        forces = [
            action_force[world_index, i] + forces[i] if i < NUM_AGENTS else forces[i]
            for i in range(entities)
        ]
        world.integrate_state(forces)
        for i, agent in enumerate(world.agents):
            new_velocity = state[entities + i]
            np.testing.assert_allclose(new_velocity, agent.state.p_vel, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(
                state[i],
                agent.state.p_pos + (new_velocity - velocities[world_index, i]) * DT,
                rtol=1e-12,
                atol=1e-15,
            )
        np.testing.assert_array_equal(
            state[NUM_AGENTS:entities], positions[world_index, NUM_AGENTS:]
        )


def test_damping_alone_keeps_three_quarters_of_the_velocity():
    """Far apart, the soft contact force is below 1e-200 and only damping acts."""
    positions = np.array([[[-0.9, 0.0], [0.0, 0.0], [0.9, 0.0], [0.0, 0.9], [0.0, -0.9]]])
    velocities = np.zeros_like(positions)
    velocities[0, :NUM_AGENTS] = [[0.4, 0.0], [0.0, -0.8], [0.2, 0.2]]
    kinematics = kinematics_of(positions, velocities)
    advance(kinematics, np.zeros((NUM_AGENTS, 2, 1)), bodies(), None, None)
    state, entities = rows_of(kinematics), len(SIZES)
    new_velocity = state[entities : entities + 3]
    np.testing.assert_allclose(new_velocity, 0.75 * velocities[0, :3], atol=1e-200)
    expected_positions = positions[0, :3] + 0.75 * velocities[0, :3] * DT
    np.testing.assert_allclose(state[:3], expected_positions, atol=1e-200)


def test_speed_is_clipped_to_the_limit_in_the_direction_of_motion():
    positions = np.array([[[-0.9, 0.0], [0.0, 0.0], [0.9, 0.0], [0.0, 0.9], [0.0, -0.9]]])
    kinematics = kinematics_of(positions)
    force = np.array([[[30.0, 40.0], [3.0, 4.0], [0.0, -100.0]]])
    limit = np.array([[1.0, 1.0, 1.3]])
    advance(kinematics, world_last(force), bodies(limit[0]), world_last(limit), None)
    velocity = rows_of(kinematics)[len(SIZES) : len(SIZES) + 3]
    np.testing.assert_allclose(velocity, [[0.6, 0.8], [0.3, 0.4], [0.0, -1.3]], atol=1e-200)
    np.testing.assert_allclose(np.linalg.norm(velocity, axis=1), [1.0, 0.5, 1.3])


def test_immobile_agents_stay_put_even_when_pushed():
    positions = np.array([[[0.0, 0.0], [0.1, 0.0], [-0.1, 0.05], [0.0, 0.9], [0.0, -0.9]]])
    kinematics = kinematics_of(positions)
    mobile = world_last(np.array([[[0.0], [1.0], [1.0]]]))
    assert np.abs(bodies().contacts.forces(kinematics)[0]).max() > 1.0
    for _ in range(5):
        advance(kinematics, np.full((NUM_AGENTS, 2, 1), 5.0), bodies(), None, mobile)
    state = rows_of(kinematics)
    np.testing.assert_array_equal(state[0], [0.0, 0.0])
    np.testing.assert_array_equal(state[len(SIZES)], [0.0, 0.0])
    assert np.linalg.norm(state[1] - positions[0, 1]) > 0.1


def test_offsets_gather_row_differences_of_any_shape():
    buffer = np.arange(5 * 2 * 3, dtype=float).reshape(5, 2, 3)  # 5 rows, 3 worlds
    offsets = Offsets(np.array([[1, 2], [4, 0]]), np.array([[0, 0], [3, 4]]))
    result = offsets(buffer)
    assert result.shape == (2, 2, 2, 3)
    np.testing.assert_array_equal(result[0, 1, :, 2], buffer[2, :, 2] - buffer[0, :, 2])
    np.testing.assert_array_equal(result[1, 0, :, 1], buffer[4, :, 1] - buffer[3, :, 1])
    # Rows 1 and 0 differ by (6, 6) in every world.
    np.testing.assert_allclose(offsets.lengths(buffer)[0, 0], np.sqrt(72.0))


def test_offsets_reject_mismatched_index_shapes():
    with pytest.raises(ValueError, match="differ"):
        Offsets(np.zeros(3, int), np.zeros(2, int))
