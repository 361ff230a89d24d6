"""Copies of live environments: every id, every face (PettingZoo parallel and AEC, Gymnasium,
``vector_env``), copied mid-episode by ``copy.deepcopy``, ``pickle``, ``cloudpickle`` and a
Ray-style out-of-band pickle (arrays come back read-only), continue exactly like the original
and independently of it, through an episode boundary and an unseeded reset."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable

import cloudpickle
import gymnasium
import numpy as np
import pytest

import mcgd_envs

MPE_EPISODE = 25


def ray_style_copy(env):
    """A pickle round trip with the arrays' bytes out of band, handed back read-only, as
    Ray's object store hands them to a worker."""
    buffers: list[pickle.PickleBuffer] = []
    data = pickle.dumps(env, protocol=5, buffer_callback=buffers.append)
    return pickle.loads(data, buffers=[buffer.raw().toreadonly() for buffer in buffers])


COPIES: dict[str, Callable] = {
    "deepcopy": copy.deepcopy,
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
    "cloudpickle": lambda env: cloudpickle.loads(cloudpickle.dumps(env)),
    "ray": ray_style_copy,
}


def assert_same(expected, actual, where: str = "") -> None:
    """Nested dicts, lists, tuples, arrays and scalars equal bit for bit."""
    if isinstance(expected, dict):
        assert isinstance(actual, dict) and expected.keys() == actual.keys(), where
        for key in expected:
            assert_same(expected[key], actual[key], f"{where}[{key!r}]")
    elif isinstance(expected, list | tuple):
        assert len(expected) == len(actual), where
        for index, (left, right) in enumerate(zip(expected, actual)):
            assert_same(left, right, f"{where}[{index}]")
    elif isinstance(expected, np.ndarray | np.generic | float | int):
        np.testing.assert_array_equal(np.asarray(actual), np.asarray(expected), err_msg=where)
    else:
        assert actual == expected, where


def steps_after_copy(env_id: str) -> tuple[int, int]:
    """(steps before the copy, steps after it): MPE episodes cross their 25-step end."""
    family = mcgd_envs.spec(env_id).family
    return (MPE_EPISODE - 5, 10) if family == "mpe" else (5, 4)


def parallel_transcript(env, steps: int, seed: int) -> list:
    """What ``steps`` steps of random actions return, resetting (unseeded) where an episode
    ends, then one more unseeded reset."""
    rng = np.random.default_rng(seed)
    record = []
    for _ in range(steps):
        actions = {
            agent: rng.uniform(-1, 1, env.action_space(agent).shape).astype(np.float32)
            for agent in env.agents
        }
        record.append(env.step(actions))
        if not env.agents:
            record.append(env.reset())
    record.append(env.reset())
    record.append(env.state())
    return record


@pytest.mark.parametrize("how", sorted(COPIES))
@pytest.mark.parametrize("env_id", mcgd_envs.registered_ids())
def test_copied_parallel_env_continues_like_the_original(env_id: str, how: str) -> None:
    before, after = steps_after_copy(env_id)
    env = mcgd_envs.make_parallel(env_id)
    env.reset(seed=3)
    parallel_transcript(env, before, seed=0)
    clone = COPIES[how](env)
    expected = parallel_transcript(env, after, seed=1)
    actual = parallel_transcript(clone, after, seed=1)
    assert_same(expected, actual)
    env.close()
    clone.close()


@pytest.mark.parametrize("env_id", ["mcgd/Spread-v0", "mcgd/HalfCheetah-2x3-Dropout-v0"])
def test_stepping_a_copy_leaves_the_original_untouched(env_id: str) -> None:
    env, twin = mcgd_envs.make_parallel(env_id), mcgd_envs.make_parallel(env_id)
    for world in (env, twin):
        world.reset(seed=0)
        parallel_transcript(world, 7, seed=2)
    clone = copy.deepcopy(env)
    parallel_transcript(clone, 30, seed=9)
    assert_same(parallel_transcript(twin, 30, seed=1), parallel_transcript(env, 30, seed=1))


@pytest.mark.parametrize("how", sorted(COPIES))
@pytest.mark.parametrize("env_id", ["mcgd/Tag-Dropout-v0", "mcgd/Ant-4x2-AttributeShift-v0"])
def test_copied_aec_env_continues_like_the_original(env_id: str, how: str) -> None:
    def transcript(env, steps: int) -> list:
        rng = np.random.default_rng(5)
        record = []
        for _ in range(steps):
            agent = env.agent_selection
            action = rng.uniform(-1, 1, env.action_space(agent).shape).astype(np.float32)
            env.step(None if env.terminations[agent] or env.truncations[agent] else action)
            record.append(env.last())
        return record

    env = mcgd_envs.make_aec(env_id)
    env.reset(seed=2)
    transcript(env, 7)
    clone = COPIES[how](env)
    assert_same(transcript(env, 9), transcript(clone, 9))


@pytest.mark.parametrize("how", sorted(COPIES))
@pytest.mark.parametrize("env_id", ["mcgd/World-AttributeShift-v0", "mcgd/HalfCheetah-2x3-v0"])
def test_copied_gymnasium_env_continues_like_the_original(env_id: str, how: str) -> None:
    def transcript(env, steps: int) -> list:
        rng = np.random.default_rng(7)
        record = []
        for _ in range(steps):
            result = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            record.append(result)
            if result[2] or result[3]:
                record.append(env.reset())
        return record

    env = gymnasium.make(env_id)
    env.reset(seed=4)
    before, after = steps_after_copy(env_id)
    transcript(env, before)
    clone = COPIES[how](env)
    assert_same(transcript(env, after), transcript(clone, after))


def vector_transcript(env, steps: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    shape = (env.num_envs, len(env.possible_agents), env.act_dim)
    record = [env.step(rng.uniform(-1, 1, shape).astype(np.float32)) for _ in range(steps)]
    record.append(env.attributes)
    record.append(env.state())
    return record


@pytest.mark.parametrize("how", sorted(COPIES))
@pytest.mark.parametrize(
    "env_id", ["mcgd/Spread-Dropout-v0", "mcgd/Tag-v0", "mcgd/HalfCheetah-2x3-AttributeShift-v0"]
)
def test_copied_vector_env_continues_like_the_original(env_id: str, how: str) -> None:
    env = mcgd_envs.vector_env(env_id, 3, seed=11)
    env.reset()
    before, after = steps_after_copy(env_id)
    vector_transcript(env, before, seed=0)
    clone = COPIES[how](env)
    assert_same(vector_transcript(env, after, seed=1), vector_transcript(clone, after, seed=1))
    clone.close()
    env.close()


@pytest.mark.parametrize("how", ["deepcopy", "ray"])
@pytest.mark.parametrize("env_id", ["mcgd/Ant-2x4-Dropout-v0", "mcgd/HalfCheetah-2x3-v0"])
def test_copied_two_process_vector_env_has_its_own_child(env_id: str, how: str) -> None:
    env = mcgd_envs.vector_env(env_id, 4, seed=2, processes=2)
    env.reset()
    vector_transcript(env, 6, seed=0)
    clone = COPIES[how](env)
    assert_same(vector_transcript(env, 5, seed=1), vector_transcript(clone, 5, seed=1))
    env.close()  # the clone's worlds live on in its own child process
    vector_transcript(clone, 2, seed=2)
    clone.close()


def test_copied_attribute_changes_stay_with_the_copy() -> None:
    env = mcgd_envs.vector_env("mcgd/Ant-4x2-v0", 2, seed=0, processes=2)
    env.reset()
    env.set_attributes(np.array([1]), power=np.array([[0.5, 1.0, 0.0, 2.0]]))
    clone = copy.deepcopy(env)
    np.testing.assert_array_equal(clone.attributes["power"][1], [0.5, 1.0, 0.0, 2.0])
    clone.set_attributes(np.array([1]), friction=np.array([0.1]))
    assert env.attributes["friction"][1] == 1.0
    np.testing.assert_allclose(
        clone.models[1].geom_friction[:, 0], 0.1 * env.models[1].geom_friction[:, 0], rtol=1e-15
    )
    env.close()
    clone.close()


def test_supersuit_concatenated_copies_step_like_the_env() -> None:
    supersuit = pytest.importorskip("supersuit")
    envs = supersuit.concat_vec_envs_v1(
        supersuit.pettingzoo_env_to_vec_env_v1(mcgd_envs.make_parallel("mcgd/Spread-v0")),
        2,
        num_cpus=0,
        base_class="gymnasium",
    )
    observations, _ = envs.reset(seed=0)
    reference = mcgd_envs.make_parallel("mcgd/Spread-v0")
    expected, _ = reference.reset(seed=0)
    np.testing.assert_array_equal(observations[:3], np.stack(list(expected.values())))
    actions = np.zeros((6, 2), np.float32)
    for _ in range(MPE_EPISODE + 3):
        observations, rewards, *_ = envs.step(actions)
        assert np.isfinite(observations).all() and np.isfinite(rewards).all()
    assert not np.array_equal(observations[:3], observations[3:])  # two worlds, two episodes
