"""The speed attribute: its standard draw, what it scales, dropout, and the interface."""

from __future__ import annotations

import numpy as np
import pytest

from mcgd_envs.mpe import spread_v0, tag_v0, world_v0
from mcgd_envs.mpe.physics import DT

from ..zero_actions import zero_actions

MODULES = [spread_v0, tag_v0, world_v0]


def far_apart_spread(env) -> None:
    """Puts Spread's agents far from each other so that contacts are negligible."""
    env._worlds.positions[0, :3] = [[-0.8, -0.8], [0.8, -0.8], [0.0, 0.8]]


@pytest.mark.parametrize("module", MODULES)
def test_standard_draw_lies_in_the_range_and_follows_the_positions(module):
    standard = module.parallel_env(info_format="nested")
    fixed = module.parallel_env(info_format="nested", speed_range=(1.0, 1.0))
    speeds = []
    for seed in range(30):
        obs_standard, infos = standard.reset(seed=seed)
        obs_fixed, fixed_infos = fixed.reset(seed=seed)
        speeds.append(infos[standard.possible_agents[0]]["attributes"]["speed"])
        # Positions are drawn before the speeds, so the speed range does not move them.
        for name in standard.possible_agents:
            np.testing.assert_array_equal(obs_standard[name], obs_fixed[name])
        np.testing.assert_array_equal(standard.attributes["speed"], speeds[-1])
        np.testing.assert_array_equal(
            fixed_infos[fixed.possible_agents[0]]["attributes"]["speed"], 1.0
        )
    speeds = np.array(speeds)
    assert speeds.shape == (30, 3) and speeds.dtype == np.float64
    assert speeds.min() >= 0.8 and speeds.max() <= 1.0
    assert speeds.std() > 0.03


def test_speed_scales_the_action_force_of_spread():
    env = spread_v0.parallel_env(info_format="nested")
    env.reset(seed=0)
    far_apart_spread(env)
    env.set_attributes(speed=np.array([0.5, 1.0, 0.25]))
    action = np.array([0.6, -0.8], dtype=np.float32)
    observations, *_ = env.step(dict.fromkeys(env.possible_agents, action))
    for name, speed in zip(env.possible_agents, [0.5, 1.0, 0.25]):
        # From rest: v = force * dt = 5 * speed * a * dt.
        np.testing.assert_allclose(observations[name][:2], 5 * speed * action * DT, rtol=1e-6)


@pytest.mark.parametrize("module", [tag_v0, world_v0])
def test_speed_scales_the_maximum_speed_of_predators(module):
    env = module.parallel_env(speed_range=(1.0, 1.0))
    env.reset(seed=3)
    env.set_attributes(speed=np.array([0.5, 0.8, 1.0]))
    push = np.array([1.0, 0.0], dtype=np.float32)
    top = np.zeros(3)
    for _ in range(6):
        observations, *_ = env.step(dict.fromkeys(env.possible_agents, push))
        top = np.maximum(top, [np.linalg.norm(observations[n][:2]) for n in env.possible_agents])
    # Force 9 * speed reaches the limit within a few steps; contacts can only slow an agent
    # below it, the clip never lets it pass it.
    assert np.all(top <= np.array([0.5, 0.8, 1.0]) + 1e-6)
    assert top[0] == pytest.approx(0.5, abs=1e-6)


@pytest.mark.parametrize("module", MODULES)
def test_dropped_agent_never_moves_while_pushing_and_being_bumped(module):
    env = module.parallel_env(info_format="nested")
    env.reset(seed=5)
    names = env.possible_agents
    # Agent 0 sits in the middle; the others start close to it and drive into it.
    env._worlds.positions[0, :3] = [[0.0, 0.0], [0.4, 0.1], [-0.35, -0.2]]
    env.set_attributes(speed=np.array([0.0, 1.0, 1.0]))
    start = env._worlds.positions[0, 0].copy()
    sizes = env.scenario.bodies.sizes
    bumps = 0
    for _ in range(env.max_cycles):
        own = env._worlds.positions[0, 0]
        actions = {names[0]: np.array([1.0, 1.0], dtype=np.float32)}
        for k in (1, 2):
            toward = own - env._worlds.positions[0, k]
            actions[names[k]] = (toward / np.linalg.norm(toward)).astype(np.float32)
        observations, *_ = env.step(actions)
        np.testing.assert_array_equal(env._worlds.positions[0, 0], start)
        np.testing.assert_array_equal(observations[names[0]][:2], 0.0)
        np.testing.assert_allclose(observations[names[0]][2:4], start, atol=1e-7)
        gaps = np.linalg.norm(env._worlds.positions[0, 1:3] - start, axis=1)
        bumps += int((gaps < sizes[0] + sizes[1:3]).sum())
    assert bumps >= 5


def test_set_attributes_takes_effect_from_the_next_step_and_updates_infos():
    env = spread_v0.parallel_env(info_format="nested")
    _, infos = env.reset(seed=1)
    before = infos["agent_0"]
    env.set_attributes(speed=np.array([0.0, 0.0, 0.0]))
    observations, _, _, _, infos = env.step(dict.fromkeys(env.possible_agents, np.ones(2)))
    for name in env.possible_agents:
        np.testing.assert_array_equal(observations[name][:2], 0.0)
        assert infos[name] is infos["agent_0"]
    np.testing.assert_array_equal(infos["agent_0"]["attributes"]["speed"], 0.0)
    assert before["attributes"]["speed"].min() >= 0.8


def test_attributes_are_a_copy_the_caller_cannot_change_the_env_through():
    env = spread_v0.parallel_env()
    env.reset(seed=2)
    speed = env.attributes["speed"]
    speed[:] = 0.0
    assert env.attributes["speed"].min() >= 0.8


@pytest.mark.parametrize(
    ("speed", "message"),
    [
        (np.ones(2), "shape"),
        (np.ones((1, 3)), "shape"),
        (np.array([1.0, -0.1, 1.0]), ">= 0"),
        (np.array([1.0, np.nan, 1.0]), "finite"),
        (np.array([1.0, np.inf, 1.0]), "finite"),
    ],
)
def test_set_attributes_rejects_bad_speeds(speed, message):
    env = tag_v0.parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.set_attributes(speed=speed)


@pytest.mark.parametrize("speed_range", [(1.0, 0.5), (-0.1, 1.0), (0.5,), (0.5, np.inf), "fast"])
def test_bad_speed_range_is_refused(speed_range):
    with pytest.raises(ValueError, match="speed_range"):
        spread_v0.parallel_env(speed_range=speed_range)


def test_the_prey_is_not_slowed_by_the_speed_attribute():
    env = tag_v0.parallel_env(
        info_format="nested", prey_policy=lambda obs: np.tile([1.0, 0.0], (len(obs), 1))
    )
    env.reset(seed=4)
    env.set_attributes(speed=np.array([0.1, 0.1, 0.1]))
    for _ in range(5):
        env.step(zero_actions(env))
    prey_speed = np.linalg.norm(env._worlds.velocities[0, 3])
    assert prey_speed == pytest.approx(1.3)
