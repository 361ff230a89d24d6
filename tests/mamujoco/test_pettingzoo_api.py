"""PettingZoo compliance, seeding, reset noise, spaces and episode limits of the parallel env."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

import mcgd_envs
from mcgd_envs.mamujoco.parallel_env import MAX_EPISODE_STEPS

from ..zero_actions import zero_actions
from .helpers import ENV_IDS, MODULES, random_actions, stacked

SINGLE_AGENT_IDS = {  # Gymnasium's single-agent env with the same reset noise and state
    "mcgd/HalfCheetah-2x3-v0": "HalfCheetah-v5",
    "mcgd/Ant-2x4-v0": "Ant-v5",
    "mcgd/Ant-4x2-v0": "Ant-v5",
}


@pytest.fixture(autouse=True)
def _quiet_infinite_bounds():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*(infinity|Box observation space).*")
        yield


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__.rsplit(".", 1)[1])
def test_parallel_api(module):
    parallel_api_test(module.parallel_env(), num_cycles=1000)


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__.rsplit(".", 1)[1])
def test_aec_api(module):
    api_test(module.env(), num_cycles=200)


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__.rsplit(".", 1)[1])
def test_seeded_envs_agree(module):
    parallel_seed_test(module.parallel_env, num_cycles=200)
    seed_test(module.env, num_cycles=50)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reset_with_a_seed_draws_gymnasiums_reset_noise(env_id):
    ours = mcgd_envs.make_parallel(env_id)
    single = gymnasium.make(SINGLE_AGENT_IDS[env_id])
    for seed in (0, 1, 123):
        ours.reset(seed=seed)
        gym_state, _ = single.reset(seed=seed)
        np.testing.assert_array_equal(ours.state(), gym_state)
    # A reset without a seed continues the generator, as Gymnasium's does.
    ours.reset()
    np.testing.assert_array_equal(ours.state(), single.reset()[0])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_episode_other_seed_other_start(env_id):
    env = mcgd_envs.make_parallel(env_id)

    def first_observations(seed):
        observations, _ = env.reset(seed=seed)
        return stacked(observations, env.possible_agents)

    np.testing.assert_array_equal(first_observations(4), first_observations(4))
    assert not np.allclose(first_observations(4), first_observations(5))


def test_halfcheetah_truncates_after_1000_steps_and_never_terminates():
    env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for step in range(1, MAX_EPISODE_STEPS + 1):
        _, _, terminated, truncated, _ = env.step(random_actions(env, rng))
        assert not any(terminated.values())
        assert all(truncated.values()) == (step == MAX_EPISODE_STEPS)
    assert env.agents == []


def test_ant_terminates_when_the_torso_leaves_the_healthy_height():
    env = mcgd_envs.make_parallel("mcgd/Ant-2x4-v0")
    env.reset(seed=0)
    env.data.qpos[2] = 1.5  # torso above healthy_z_range (0.2, 1.0): still unhealthy after 5 steps
    _, rewards, terminated, truncated, _ = env.step(zero_actions(env))
    assert all(terminated.values()) and not any(truncated.values())
    assert env.agents == []
    # An unhealthy step earns no healthy reward: reward = velocity - costs, well below 1.
    assert rewards["agent_0"] < 0.5


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spaces_and_dtypes(env_id):
    env = mcgd_envs.make_parallel(env_id)
    observations, infos = env.reset(seed=0)
    observations, rewards, _, _, _ = env.step(random_actions(env, np.random.default_rng(0)))
    for agent in env.possible_agents:
        assert env.observation_space(agent).dtype == np.float64
        assert env.observation_space(agent).contains(observations[agent])
        assert env.action_space(agent) == gymnasium.spaces.Box(
            -1, 1, env.action_space(agent).shape, np.float32
        )
        assert isinstance(rewards[agent], float)
    assert env.state_space.contains(env.state())
    assert len({rewards[agent] for agent in env.possible_agents}) == 1  # a shared team reward


def test_observations_are_fresh_arrays_every_step():
    env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0")
    first, _ = env.reset(seed=0)
    kept = first["agent_0"].copy()
    env.step(random_actions(env, np.random.default_rng(0)))
    np.testing.assert_array_equal(first["agent_0"], kept)
    state = env.state()
    state[:] = 0.0
    assert np.abs(env.state()).sum() > 0


def test_state_before_reset_is_an_error():
    with pytest.raises(RuntimeError, match="reset"):
        mcgd_envs.make_parallel("mcgd/Ant-4x2-v0").state()
