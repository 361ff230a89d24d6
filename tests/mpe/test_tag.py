"""Tag's entities, observation layouts, the bound penalty and the chase rewards."""

from __future__ import annotations

import numpy as np
import pytest

from mcgd_envs.mpe.predator_prey import bound_penalty
from mcgd_envs.mpe.tag import TagScenario

from .kinematics import kinematics_of, observe, rewards

OBSTACLES = [[0.6, 0.6], [-0.6, 0.6]]


@pytest.fixture(scope="module")
def scenario():
    return TagScenario()


def test_entities_are_omars(scenario):
    bodies = scenario.bodies
    np.testing.assert_array_equal(bodies.sizes, [0.075] * 3 + [0.05, 0.2, 0.2])
    np.testing.assert_array_equal(bodies.colliding, True)
    np.testing.assert_array_equal(bodies.force_scale, [9.0, 9.0, 9.0, 16.0])
    np.testing.assert_array_equal(bodies.max_speed, [1.0, 1.0, 1.0, 1.3])
    np.testing.assert_array_equal(scenario.spawn_high[:, 0], [1.0] * 4 + [0.9] * 2)
    assert (scenario.obs_dim, scenario.prey_obs_dim) == (16, 14)


def test_observation_layouts_of_predators_and_prey(scenario):
    agents = np.array([[0.1, 0.0], [0.0, 0.3], [-0.2, -0.1], [0.4, -0.4]])
    velocities = np.zeros((6, 2))
    velocities[:4] = [[0.1, 0.0], [0.2, 0.0], [0.3, 0.0], [0.0, -1.2]]
    buffer = kinematics_of(np.vstack([agents, OBSTACLES]), velocities)
    predators, prey = observe(scenario, buffer)
    obstacles = np.array(OBSTACLES)
    expected_predator_2 = np.concatenate(
        [
            velocities[2],
            agents[2],
            *(obstacles - agents[2]),
            agents[0] - agents[2],
            agents[1] - agents[2],
            agents[3] - agents[2],
            velocities[3],
        ]
    )
    np.testing.assert_allclose(predators[0, 2], expected_predator_2)
    expected_prey = np.concatenate(
        [velocities[3], agents[3], *(obstacles - agents[3]), *(agents[:3] - agents[3])]
    )
    np.testing.assert_allclose(prey[0], expected_prey)


@pytest.mark.parametrize(
    ("x", "penalty"),
    [
        (0.0, 0.0),
        (0.89, 0.0),
        (-0.95, 0.5),
        (0.999, 0.99),
        (1.0, 1.0),
        (1.5, np.e),
        (2.5, 10.0),
        (1e4, 10.0),
    ],
)
def test_bound_penalty(x, penalty):
    assert bound_penalty(np.array([x]))[0] == pytest.approx(penalty)


def test_chase_rewards_count_every_touching_predator(scenario):
    # Predators 0 and 1 touch the prey (centre distance < 0.125), predator 2 does not.
    prey = np.array([0.95, 0.0])
    agents = np.array([prey + [0.1, 0.0], prey + [0.0, 0.1], prey + [-0.5, 0.0], prey])
    predators, prey_reward = rewards(scenario, kinematics_of(np.vstack([agents, OBSTACLES])))
    shaping = 0.1 * (0.1 + 0.1 + 0.5)
    np.testing.assert_allclose(predators, [[20.0 - shaping] * 3])
    np.testing.assert_allclose(prey_reward, [shaping - 20.0 - 0.5])
