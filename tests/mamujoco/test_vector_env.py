"""The vector env: the VectorEnv interface, and world b == a parallel env seeded seed + b."""

from __future__ import annotations

import multiprocessing
import time
from multiprocessing import shared_memory

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.actions import InvalidActionError
from mcgd_envs.mamujoco.vector_env import TWO_PROCESSES_FROM
from mcgd_envs.mamujoco.world_process import WorldProcess

from .helpers import ENV_IDS, stacked


def bang_bang_actions(rng, shape):
    """Random +-1 actions: the ant falls over within tens of steps, so episodes end often."""
    return np.sign(rng.uniform(-1, 1, shape)).astype(np.float32)


@pytest.mark.parametrize("processes", [1, 2])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_worlds_follow_single_envs_across_auto_resets(env_id, processes):
    num_envs, seed = 3, 20
    batch = mcgd_envs.vector_env(env_id, num_envs, seed=seed, processes=processes)
    singles = [mcgd_envs.make_parallel(env_id) for _ in range(num_envs)]
    names = batch.possible_agents
    obs, _ = batch.reset()
    for world, env in enumerate(singles):
        single_obs, _ = env.reset(seed=seed + world)
        np.testing.assert_array_equal(obs[world], stacked(single_obs, names).astype(np.float32))
    rng = np.random.default_rng(0)
    steps = 1010 if "HalfCheetah" in env_id else 150
    shape = (num_envs, len(names), batch.act_dim)
    episodes_ended = 0
    for _ in range(steps):
        actions = bang_bang_actions(rng, shape)
        obs, rewards, terminated, truncated, infos = batch.step(actions)
        for world, env in enumerate(singles):
            single = env.step(dict(zip(names, actions[world])))
            last = stacked(single[0], names).astype(np.float32)
            np.testing.assert_array_equal(infos["final_obs"][world], last)
            np.testing.assert_array_equal(
                infos["final_state"][world], env.state().astype(np.float32)
            )
            np.testing.assert_array_equal(rewards[world], np.float32(single[1]["agent_0"]))
            assert terminated[world] == single[2]["agent_0"]
            assert truncated[world] == single[3]["agent_0"]
            if not env.agents:
                episodes_ended += 1
                last = stacked(env.reset()[0], names).astype(np.float32)
            np.testing.assert_array_equal(obs[world], last)
    assert episodes_ended >= num_envs


def test_one_and_two_processes_give_identical_batches():
    results = []
    for processes in (1, 2):
        batch = mcgd_envs.vector_env("mcgd/Ant-2x4-v0", 5, seed=1, processes=processes)
        batch.reset()
        rng = np.random.default_rng(2)
        for _ in range(60):
            out = batch.step(bang_bang_actions(rng, (5, 2, 4)))
        results.append((out[0], out[1], batch.state()))
        batch.close()
    for ours, theirs in zip(*results):
        np.testing.assert_array_equal(ours, theirs)


def test_shapes_and_dtypes_follow_the_interface():
    batch = mcgd_envs.vector_env("mcgd/Ant-4x2-v0", 4, seed=0)
    assert (batch.num_envs, batch.obs_dim, batch.act_dim, batch.state_dim) == (4, 42, 2, 105)
    assert batch.possible_agents == ("agent_0", "agent_1", "agent_2", "agent_3")
    assert batch.single_observation_space.shape == (42,)
    assert batch.single_action_space.dtype == np.float32
    assert len(batch.np_random) == 4
    obs, infos = batch.reset()
    assert obs.shape == (4, 4, 42) and obs.dtype == np.float32
    obs, rewards, terminated, truncated, infos = batch.step(np.zeros((4, 4, 2), np.float32))
    assert rewards.shape == (4, 4) and rewards.dtype == np.float32
    assert terminated.dtype == truncated.dtype == np.bool_ and terminated.shape == (4,)
    assert infos["final_obs"].shape == (4, 4, 42)
    assert infos["final_state"].shape == batch.state().shape == (4, 105)
    assert infos["attributes"]["power"].shape == (4, 4)


def test_reset_with_a_seed_reseeds_every_world():
    batch = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", 3, seed=0)
    first, _ = batch.reset(seed=9)
    again, _ = batch.reset(seed=9)
    np.testing.assert_array_equal(first, again)
    single = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0")
    single_obs, _ = single.reset(seed=11)
    np.testing.assert_array_equal(
        first[2], stacked(single_obs, batch.possible_agents).astype(np.float32)
    )


def test_attributes_differ_per_world():
    batch = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", 3, seed=0)
    batch.set_attributes(np.array([0, 2]), power=[[0.8, 1.2], [1.1, 0.9]], density=[1.25, 0.75])
    attributes = batch.attributes
    np.testing.assert_array_equal(attributes["power"], [[0.8, 1.2], [1.0, 1.0], [1.1, 0.9]])
    np.testing.assert_array_equal(attributes["density"], [1.25, 1.0, 0.75])
    np.testing.assert_array_equal(attributes["friction"], [1.0, 1.0, 1.0])
    models = batch.models
    assert models[0].actuator_gear[0, 0] == 120.0 * 0.8 and models[1].actuator_gear[0, 0] == 120.0
    assert models[2].body_mass[1] == models[1].body_mass[1] * 0.75
    _, infos = batch.reset()  # a reset puts the standard attributes back
    np.testing.assert_array_equal(infos["attributes"]["density"], [1.0, 1.0, 1.0])
    assert models[0].actuator_gear[0, 0] == 120.0


@pytest.mark.parametrize("processes", [1, 2])  # with 2, world 1 lives in the child process
def test_a_world_with_attributes_follows_a_single_env_with_the_same_attributes(processes):
    batch = mcgd_envs.vector_env("mcgd/Ant-2x4-v0", 2, seed=5, processes=processes)
    single = mcgd_envs.make_parallel("mcgd/Ant-2x4-v0")
    batch.reset()
    single.reset(seed=6)
    batch.set_attributes(np.array([1]), power=[[1.2, 0.8]], friction=[0.7], density=[1.1])
    single.set_attributes(power=[1.2, 0.8], friction=0.7, density=1.1)
    rng = np.random.default_rng(0)
    for _ in range(30):
        actions = rng.uniform(-1, 1, (2, 2, 4)).astype(np.float32)
        batch.step(actions)
        single.step(dict(zip(single.possible_agents, actions[1])))
    np.testing.assert_array_equal(batch.state()[1], single.state().astype(np.float32))


@pytest.mark.parametrize(
    ("worlds", "values", "message"),
    [
        (np.array([0, 3]), {"density": [1.0, 1.0]}, r"distinct indices in \[0, 3\)"),
        (np.array([0.5]), {"density": [1.0]}, "int world indices"),
        (np.array([0]), {"power": [1.0, 1.0]}, r"power must have shape \(1, 2\)"),
        (np.array([0]), {"speed": [1.0]}, r"unknown attribute\(s\) \['speed'\]"),
    ],
)
def test_invalid_set_attributes_are_rejected(worlds, values, message):
    batch = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", 3)
    with pytest.raises(ValueError, match=message):
        batch.set_attributes(worlds, **values)


def test_bad_actions_are_rejected():
    batch = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", 2, seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        batch.step(np.zeros((2, 2, 3)))
    batch.reset()
    with pytest.raises(InvalidActionError, match=r"shape \(2, 3\), expected \(2, 2, 3\)"):
        batch.step(np.zeros((2, 3)))
    with pytest.raises(InvalidActionError, match="NaN or inf"):
        batch.step(np.full((2, 2, 3), np.inf))


def test_two_processes_are_the_default_for_large_batches_only():
    threshold = TWO_PROCESSES_FROM["half_cheetah.xml"]
    small = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", threshold - 1)
    large = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", threshold)
    ant = mcgd_envs.vector_env("mcgd/Ant-2x4-v0", TWO_PROCESSES_FROM["ant.xml"])
    assert small._worlds._child is None and large._worlds._child is not None
    assert ant._worlds._child is not None and threshold > TWO_PROCESSES_FROM["ant.xml"]
    large.close()
    ant.close()


def test_a_dead_child_process_is_reported():
    batch = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", 2, seed=0, processes=2)
    batch.reset()
    child = batch._worlds._child._process
    child.kill()
    child.join()
    with pytest.raises(RuntimeError, match="child process .* ended unexpectedly.*processes=1"):
        batch.step(np.zeros((2, 2, 3), np.float32))
    batch.close()


def test_closing_ends_the_child_process_and_frees_its_memory():
    batch = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", 2, seed=0, processes=2)
    child = batch._worlds._child
    memory_name = child._memory.name
    batch.close()
    batch.close()  # idempotent
    assert not child._process.is_alive()
    with pytest.raises(FileNotFoundError):
        shared_memory.SharedMemory(name=memory_name)


def test_the_child_stays_ready_only_in_a_tight_loop(monkeypatch):
    hints = []
    start_advance = WorldProcess.start_advance

    def recording(self, ctrl, stay_ready=False, moving=None):
        hints.append(stay_ready)
        start_advance(self, ctrl, stay_ready, moving)

    monkeypatch.setattr(WorldProcess, "start_advance", recording)
    batch = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", 2, seed=0, processes=2)
    batch.reset()
    actions = np.zeros((2, 2, 3), np.float32)
    for _ in range(20):
        batch.step(actions)
    time.sleep(0.01)  # the caller's own work between two steps
    batch.step(actions)
    batch.close()
    assert not hints[0] and any(hints[1:20]) and not hints[20]


def _child_of_a_vector_env_built_here(_) -> bool:
    batch = mcgd_envs.vector_env("mcgd/Ant-2x4-v0", TWO_PROCESSES_FROM["ant.xml"], seed=0)
    return batch._worlds._child is not None


def test_a_daemonic_process_steps_every_world_itself():
    with multiprocessing.get_context("fork").Pool(1) as pool:  # Pool workers are daemonic
        assert pool.map(_child_of_a_vector_env_built_here, [0]) == [False]
