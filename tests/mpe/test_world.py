"""World's entities, its in-forest flags, optional forest hiding and the food rewards."""

from __future__ import annotations

import numpy as np

from mcgd_envs.mpe.world import WorldScenario

from .kinematics import kinematics_of, observe, rewards

OBSTACLE = [[0.0, -0.7]]
FOOD = [[0.5, 0.5], [-0.5, 0.5]]
FORESTS = [[0.5, -0.2], [-0.5, -0.2]]
LANDMARKS = OBSTACLE + FOOD + FORESTS


def test_entities_are_omars():
    bodies = WorldScenario().bodies
    np.testing.assert_array_equal(bodies.sizes, [0.075] * 3 + [0.045, 0.2, 0.03, 0.03, 0.3, 0.3])
    np.testing.assert_array_equal(bodies.colliding, [True] * 5 + [False] * 4)
    np.testing.assert_array_equal(bodies.max_speed, [1.0, 1.0, 1.0, 1.3])
    scenario = WorldScenario()
    assert (scenario.obs_dim, scenario.prey_obs_dim) == (24, 22)


def in_forest_states():
    """Predator 0 in forest 0, predator 1 in forest 1, predator 2 outside, prey in forest 0."""
    agents = [[0.55, -0.2], [-0.45, -0.25], [0.0, 0.3], [0.4, -0.1]]
    velocities = np.zeros((9, 2))
    velocities[3] = [0.7, -0.3]
    return kinematics_of(np.vstack([agents, LANDMARKS]), velocities), np.array(agents)


def test_in_forest_flags_close_every_observation():
    predators, prey = observe(WorldScenario(), in_forest_states()[0])
    np.testing.assert_array_equal(predators[0, :, -2:], [[1, -1], [-1, 1], [-1, -1]])
    np.testing.assert_array_equal(prey[0, -2:], [1, -1])


def test_without_hiding_everyone_sees_everyone_as_in_omar():
    buffer, agents = in_forest_states()
    predators, prey = observe(WorldScenario(), buffer)
    landmarks = np.array(LANDMARKS)
    expected = np.concatenate(
        [
            np.zeros(2),
            agents[2],
            *(landmarks - agents[2]),
            *(agents[[0, 1, 3]] - agents[2]),
            [0.7, -0.3],
            [-1, -1],
        ]
    )
    np.testing.assert_allclose(predators[0, 2], expected)
    np.testing.assert_allclose(prey[0, 14:20], (agents[:3] - agents[3]).ravel())


def test_forest_hiding_zeroes_agents_outside_the_observers_forest():
    buffer, agents = in_forest_states()
    predators, prey = observe(WorldScenario(forest_hiding=True), buffer)
    others = slice(14, 20)
    # Predator 2 (outside) sees nobody in a forest: all three offsets and the prey velocity vanish.
    np.testing.assert_array_equal(predators[0, 2, others], 0.0)
    np.testing.assert_array_equal(predators[0, 2, 20:22], 0.0)
    # Predator 0 shares forest 0 with the prey: it sees the prey, not the others.
    np.testing.assert_allclose(predators[0, 0, 18:20], agents[3] - agents[0])
    np.testing.assert_allclose(predators[0, 0, 20:22], [0.7, -0.3])
    np.testing.assert_array_equal(predators[0, 0, 14:18], 0.0)
    # The prey sees predator 0 only.
    np.testing.assert_allclose(prey[0, 14:16], agents[0] - agents[3])
    np.testing.assert_array_equal(prey[0, 16:20], 0.0)


def test_prey_earns_food_touches_and_food_distance():
    scenario = WorldScenario()
    prey = np.array([0.5, 0.45])  # touches food 0 (distance 0.05 < 0.075)
    agents = [[-0.9, -0.9], [-0.8, -0.9], [-0.9, -0.8], prey]
    predators, prey_reward = rewards(scenario, kinematics_of(np.vstack([agents, LANDMARKS])))
    distances = np.linalg.norm(np.array(agents[:3]) - prey, axis=1)
    np.testing.assert_allclose(predators, [[-0.1 * distances.sum()] * 3])
    np.testing.assert_allclose(prey_reward, [0.1 * distances.sum() + 2.0 + 0.05 * 0.05])
