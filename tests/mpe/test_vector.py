"""The vector env: the VectorEnv interface, and world b == a parallel env seeded seed + b."""

from __future__ import annotations

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.actions import InvalidActionError
from mcgd_envs.mpe import spread_v0, tag_v0, world_v0

MODULES = [spread_v0, tag_v0, world_v0]


@pytest.mark.parametrize("module", MODULES)
def test_worlds_follow_the_trajectories_of_single_envs_across_auto_resets(module):
    num_envs, seed, episodes, max_cycles = 4, 30, 3, 9
    batch = module.vector_env(num_envs, seed=seed, max_cycles=max_cycles)
    singles = [
        module.parallel_env(info_format="nested", max_cycles=max_cycles) for _ in range(num_envs)
    ]
    names = batch.possible_agents
    obs, infos = batch.reset()
    for world, env in enumerate(singles):
        single_obs, single_infos = env.reset(seed=seed + world)
        np.testing.assert_array_equal(obs[world], np.stack([single_obs[n] for n in names]))
        np.testing.assert_array_equal(
            infos["attributes"]["speed"][world], single_infos[names[0]]["attributes"]["speed"]
        )
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(episodes * max_cycles):
        actions = rng.uniform(-1, 1, (num_envs, len(names), 2)).astype(np.float32)
        obs, rewards, terminated, truncated, infos = batch.step(actions)
        assert not terminated.any()
        for world, env in enumerate(singles):
            single_obs, single_rewards, _, single_trunc, single_infos = env.step(
                dict(zip(names, actions[world]))
            )
            last = np.stack([single_obs[n] for n in names])
            np.testing.assert_array_equal(infos["final_obs"][world], last)
            np.testing.assert_array_equal(infos["final_state"][world], env.state())
            np.testing.assert_array_equal(
                rewards[world], np.float32([single_rewards[n] for n in names])
            )
            if "prey_reward" in infos:
                assert infos["prey_reward"][world] == np.float32(
                    single_infos[names[0]]["prey_reward"]
                )
            assert truncated[world] == single_trunc[names[0]]
            if truncated[world]:
                resets += 1
                single_obs, single_infos = env.reset()
                last = np.stack([single_obs[n] for n in names])
                np.testing.assert_array_equal(
                    infos["attributes"]["speed"][world],
                    single_infos[names[0]]["attributes"]["speed"],
                )
            np.testing.assert_array_equal(obs[world], last)
    assert resets == num_envs * episodes


@pytest.mark.parametrize("module", MODULES)
def test_shapes_and_dtypes_follow_the_interface(module):
    batch = module.vector_env(5, seed=0)
    obs, infos = batch.reset()
    dim = batch.obs_dim
    assert batch.possible_agents == tuple(module.parallel_env().possible_agents)
    assert (batch.act_dim, batch.state_dim) == (2, 3 * dim)
    assert batch.single_observation_space.shape == (dim,)
    assert batch.single_action_space.shape == (2,)
    assert batch.single_action_space.dtype == np.float32
    assert len(batch.np_random) == 5
    assert obs.shape == (5, 3, dim) and obs.dtype == np.float32
    assert infos["attributes"]["speed"].shape == (5, 3)
    obs, rewards, terminated, truncated, infos = batch.step(np.zeros((5, 3, 2)))
    assert rewards.shape == (5, 3) and rewards.dtype == np.float32
    assert terminated.shape == truncated.shape == (5,)
    assert terminated.dtype == truncated.dtype == bool
    assert batch.state().shape == (5, 3 * dim)
    assert infos["final_state"].shape == (5, 3 * dim)


def test_registry_builds_the_vector_env():
    batch = mcgd_envs.vector_env("mcgd/Tag-v0", num_envs=3, seed=1)
    obs, _ = batch.reset()
    single, _ = mcgd_envs.make_parallel("mcgd/Tag-v0").reset(seed=2)
    np.testing.assert_array_equal(obs[1, 0], single["predator_0"])


def test_reset_with_a_seed_reseeds_every_world():
    batch = spread_v0.vector_env(3, seed=0)
    first, _ = batch.reset()
    batch.reset()
    again, _ = batch.reset(seed=0)
    np.testing.assert_array_equal(first, again)
    other, _ = batch.reset(seed=1)
    np.testing.assert_array_equal(other[0], first[1])


def test_set_attributes_changes_only_the_named_worlds_from_the_next_step():
    batch = spread_v0.vector_env(4, seed=0)
    batch.reset()
    before = batch.attributes["speed"]
    batch.set_attributes(np.array([2, 0]), speed=np.array([[0.0, 0.0, 0.0], [0.5, 0.6, 0.7]]))
    speed = batch.attributes["speed"]
    np.testing.assert_array_equal(speed[[1, 3]], before[[1, 3]])
    np.testing.assert_array_equal(speed[0], [0.5, 0.6, 0.7])
    obs, _, _, _, infos = batch.step(np.ones((4, 3, 2)))
    np.testing.assert_array_equal(obs[2, :, :2], 0.0)
    assert np.abs(obs[1, :, :2]).min() > 0
    np.testing.assert_array_equal(infos["attributes"]["speed"], speed)


@pytest.mark.parametrize(
    ("worlds", "values", "message"),
    [
        (np.array([0]), {"speed": np.ones((2, 3))}, "shape"),
        (np.array([0]), {"speed": -np.ones((1, 3))}, ">= 0"),
        (np.array([4]), {"speed": np.ones((1, 3))}, r"\[0, 4\)"),
        (np.array([0.5]), {"speed": np.ones((1, 3))}, "integer"),
        (np.array([0]), {"power": np.ones((1, 3))}, "'speed'"),
    ],
)
def test_set_attributes_rejects_bad_input(worlds, values, message):
    batch = spread_v0.vector_env(4, seed=0)
    with pytest.raises(ValueError, match=message):
        batch.set_attributes(worlds, **values)


def test_bad_actions_raise_invalid_action_error():
    batch = spread_v0.vector_env(2, seed=0)
    batch.reset()
    with pytest.raises(InvalidActionError, match="shape"):
        batch.step(np.zeros((2, 3)))
    with pytest.raises(InvalidActionError, match="NaN"):
        batch.step(np.full((2, 3, 2), np.nan))


def test_step_before_reset_is_refused():
    with pytest.raises(RuntimeError, match="reset"):
        spread_v0.vector_env(2).step(np.zeros((2, 3, 2)))


def test_final_obs_of_an_ending_step_differs_from_the_new_first_obs():
    batch = tag_v0.vector_env(2, seed=0, max_cycles=3)
    batch.reset()
    for step in range(3):
        obs, _, _, truncated, infos = batch.step(np.zeros((2, 3, 2)))
        assert (infos["final_obs"] is obs) == (step < 2)
    assert truncated.all()
    assert not np.array_equal(infos["final_obs"], obs)
