"""Spread's entities, observation layout and reward, on hand-made states."""

from __future__ import annotations

import numpy as np
import pytest

from mcgd_envs.mpe.spread import SpreadScenario

from .kinematics import kinematics_of, observe, rewards

LANDMARKS = [[-0.5, -0.5], [0.5, -0.5], [0.0, 0.6]]


@pytest.fixture(scope="module")
def scenario():
    return SpreadScenario()


def test_entities_are_omars(scenario):
    bodies = scenario.bodies
    np.testing.assert_array_equal(bodies.sizes, [0.15] * 3 + [0.05] * 3)
    np.testing.assert_array_equal(bodies.colliding, [True] * 3 + [False] * 3)
    np.testing.assert_array_equal(bodies.force_scale, [5.0] * 3)
    assert bodies.max_speed is None
    assert bodies.contacts.incidence.shape == (3, 3)  # the three agent pairs only
    np.testing.assert_array_equal(scenario.spawn_low, -1.0)
    np.testing.assert_array_equal(scenario.spawn_high, 1.0)


def test_observation_is_velocity_position_landmarks_others_and_silent_channel(scenario):
    agents = np.array([[0.1, 0.2], [-0.3, 0.4], [0.5, -0.6]])
    velocities = np.zeros((6, 2))
    velocities[:3] = [[0.01, 0.02], [0.03, 0.04], [0.05, 0.06]]
    observations, prey = observe(
        scenario, kinematics_of(np.vstack([agents, LANDMARKS]), velocities)
    )
    assert prey is None and observations.shape == (1, 3, 18)
    landmarks = np.array(LANDMARKS)
    expected = np.concatenate(
        [
            velocities[1],
            agents[1],
            *(landmarks - agents[1]),
            agents[0] - agents[1],
            agents[2] - agents[1],
            np.zeros(4),
        ]
    )
    np.testing.assert_allclose(observations[0, 1], expected)


def test_agents_on_separate_landmarks_earn_the_capped_coverage(scenario):
    agents = np.array(LANDMARKS) + [0.02, 0.0]
    learner_rewards, prey = rewards(scenario, kinematics_of(np.vstack([agents, LANDMARKS])))
    assert prey is None
    np.testing.assert_allclose(learner_rewards, [[30.0, 30.0, 30.0]])


def test_coverage_uses_the_nearest_agent_of_every_landmark(scenario):
    agents = [[-0.5, 0.0], [0.5, 0.0], [3.0, 3.0]]
    learner_rewards, _ = rewards(scenario, kinematics_of(np.vstack([agents, LANDMARKS])))
    nearest = [0.5, 0.5, np.hypot(0.5, 0.6)]
    np.testing.assert_allclose(learner_rewards, [[sum(1 / d for d in nearest)] * 3])


def test_each_touching_neighbour_costs_five(scenario):
    # Agents 0-1 and 1-2 touch (centre distance 0.25 < 0.3); 0-2 do not (0.5).
    agents = [[0.0, 0.0], [0.25, 0.0], [0.5, 0.0]]
    learner_rewards, _ = rewards(scenario, kinematics_of(np.vstack([agents, LANDMARKS])))
    coverage = learner_rewards[0, 1] + 10.0
    expected = [coverage - 5.0, coverage - 10.0, coverage - 5.0]
    np.testing.assert_allclose(learner_rewards[0], expected)
