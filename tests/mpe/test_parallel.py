"""The PettingZoo face of the MPE tasks: PettingZoo's own compliance tests, then our rules."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
)

import mcgd_envs
from mcgd_envs.actions import InvalidActionError
from mcgd_envs.mpe import spread_v0, tag_v0, world_v0

from ..zero_actions import zero_actions

MODULES = [spread_v0, tag_v0, world_v0]
IDS = ["mcgd/Spread-v0", "mcgd/Tag-v0", "mcgd/World-v0"]
DIMS = {spread_v0: 18, tag_v0: 16, world_v0: 24}


@pytest.fixture(autouse=True)
def _quiet_pettingzoo_advice():
    # PettingZoo warns that Box(-inf, inf) observations are "probably too low/high"; MPE's are.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*observation space value is.*infinity.*")
        yield


@pytest.mark.parametrize("module", MODULES)
def test_parallel_api(module):
    parallel_api_test(module.parallel_env(), num_cycles=200)


@pytest.mark.parametrize("module", MODULES)
def test_aec_api(module):
    api_test(module.env(), num_cycles=200)


@pytest.mark.parametrize("module", MODULES)
def test_parallel_seed(module):
    parallel_seed_test(module.parallel_env, num_cycles=60)


@pytest.mark.parametrize("module", MODULES)
def test_max_cycles(module):
    max_cycles_test(module)


@pytest.mark.parametrize("module", MODULES)
def test_unsupported_render_mode_is_refused_with_the_supported_modes_named(module):
    with pytest.raises(ValueError, match=r"\['human', 'rgb_array'\]"):
        module.parallel_env(render_mode="ansi")


@pytest.mark.parametrize("module", MODULES)
def test_spaces_metadata_and_state(module):
    env = module.parallel_env(info_format="nested")
    name = module.__name__.rsplit(".", 1)[1]
    assert env.metadata == {
        "name": name,
        "render_modes": ["human", "rgb_array"],
        "is_parallelizable": True,
        "render_fps": 10,
    }
    assert env.metadata is not type(env).__mro__[1].metadata
    dim = DIMS[module]
    for agent in env.possible_agents:
        assert env.observation_space(agent).shape == (dim,)
        assert env.observation_space(agent).dtype == np.float32
        assert env.action_space(agent) == gymnasium.spaces.Box(-1, 1, (2,), np.float32)
    assert env.state_space.shape == (3 * dim,)
    observations, _ = env.reset(seed=0)
    state = env.state()
    assert state.shape == (3 * dim,) and state.dtype == np.float32
    np.testing.assert_array_equal(state, np.concatenate([observations[a] for a in env.agents]))


@pytest.mark.parametrize("module", MODULES)
def test_episodes_are_truncated_after_max_cycles_and_never_terminate(module):
    env = module.parallel_env(max_cycles=7)
    env.reset(seed=0)
    for step in range(7):
        _, _, terminations, truncations, _ = env.step(zero_actions(env))
        assert not any(terminations.values())
        assert all(truncations.values()) == (step == 6)
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step(zero_actions(env))


def test_default_episode_is_25_steps():
    env = spread_v0.parallel_env()
    assert env.max_cycles == 25


ZEROS = {f"agent_{i}": np.zeros(2) for i in range(3)}


@pytest.mark.parametrize(
    ("actions", "problem"),
    [
        ({"agent_0": np.zeros(3)}, "shape"),
        ({"agent_0": np.zeros((1, 2))}, "shape"),
        ({**ZEROS, "agent_0": np.array([np.nan, 0.0])}, "NaN"),
        ({**ZEROS, "agent_0": np.array([np.inf, 0.0])}, "NaN or inf"),
        ({"agent_7": np.zeros(2)}, "unknown agent"),
    ],
)
def test_bad_actions_raise_invalid_action_error(actions, problem):
    env = spread_v0.parallel_env()
    env.reset(seed=0)
    with pytest.raises(InvalidActionError, match=problem):
        env.step(actions)


@pytest.mark.parametrize("module", MODULES)
def test_out_of_range_actions_are_clipped_to_the_bounds(module):
    wild, clipped = module.parallel_env(), module.parallel_env()
    wild.reset(seed=9)
    clipped.reset(seed=9)
    big = np.array([7.0, -3.5], dtype=np.float32)
    for _ in range(3):
        first = wild.step(dict.fromkeys(wild.possible_agents, big))
        second = clipped.step(dict.fromkeys(clipped.possible_agents, np.clip(big, -1, 1)))
        for name in wild.possible_agents:
            np.testing.assert_array_equal(first[0][name], second[0][name])
            assert first[1][name] == second[1][name]


@pytest.mark.parametrize("actions", [{"agent_1": np.zeros(2)}, {}])
def test_a_missing_agent_is_rejected(actions):
    env = spread_v0.parallel_env()
    env.reset(seed=4)
    with pytest.raises(InvalidActionError, match=r"no action for agent\(s\) \['agent_0'"):
        env.step(actions)


@pytest.mark.parametrize(
    "value", [np.array(["0.5", "0.1"]), np.array([True, False]), np.array([0.5j, 0.1])]
)
def test_values_that_are_not_real_numbers_are_rejected(value):
    env = spread_v0.parallel_env()
    env.reset(seed=4)
    actions = {"agent_0": value, "agent_1": np.zeros(2), "agent_2": np.zeros(2)}
    with pytest.raises(InvalidActionError, match="of real numbers, got"):
        env.step(actions)


@pytest.mark.parametrize("module", MODULES)
def test_reset_with_a_seed_repeats_and_without_continues_the_generator(module):
    env = module.parallel_env()
    first, _ = env.reset(seed=21)
    following, _ = env.reset()
    again, _ = env.reset(seed=21)
    name = env.possible_agents[0]
    np.testing.assert_array_equal(first[name], again[name])
    assert not np.array_equal(first[name], following[name])


def test_np_random_is_the_seeded_generator_of_resets():
    env = spread_v0.parallel_env()
    env.reset(seed=3)
    generator = env.np_random
    assert isinstance(generator, np.random.Generator)
    env.reset()
    assert env.np_random is generator


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_joint_view_gives_the_mean_team_reward(env_id):
    env = gymnasium.make(env_id)
    observation, info = env.reset(seed=0)
    assert set(observation) == set(mcgd_envs.make_parallel(env_id).possible_agents)
    for _ in range(3):
        observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert reward == pytest.approx(np.mean(list(info["rewards"].values())))
        assert info["state"].shape == env.unwrapped.parallel.state_space.shape
        assert not terminated and not truncated


@pytest.mark.parametrize("module", MODULES)
def test_prey_reward_is_reported_only_where_there_is_a_prey(module):
    env = module.parallel_env(info_format="nested")
    env.reset(seed=0)
    *_, infos = env.step(zero_actions(env))
    info = infos[env.possible_agents[0]]
    assert ("prey_reward" in info) == (module is not spread_v0)
    assert set(info) <= {"attributes", "prey_reward"}
