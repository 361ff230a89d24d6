"""``gymnasium.make_vec(id, B)``: the batched engine behind the joint view's spaces, step for step
what Gymnasium's ``SyncVectorEnv`` of ``gymnasium.make(id)`` returns (same-step autoreset)."""

from __future__ import annotations

import copy
import pickle

import cloudpickle
import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

import mcgd_envs
from mcgd_envs.gymnasium_vector import JointVectorEnv

ALL_IDS = mcgd_envs.registered_ids()
SHORT_EPISODE = 4
"""``max_cycles`` of the comparisons with ``SyncVectorEnv``, so that they cross autoresets."""
TOLERANCE = {"rtol": 1e-6, "atol": 1e-6}
"""The engine returns MuJoCo's float64 observations and rewards rounded to float32 once."""
COPIES = {
    "deepcopy": copy.deepcopy,
    "pickle": lambda envs: pickle.loads(pickle.dumps(envs)),
    "cloudpickle": lambda envs: cloudpickle.loads(cloudpickle.dumps(envs)),
}


def vector_pair(env_id: str, num_envs: int, **kwargs) -> tuple[VectorEnv, VectorEnv]:
    """``make_vec(env_id, num_envs)`` with the vector entry point, and with ``"sync"`` and
    same-step autoreset (the engine's mode)."""
    ours = gymnasium.make_vec(env_id, num_envs, "vector_entry_point", **kwargs)
    sync = gymnasium.make_vec(
        env_id,
        num_envs,
        "sync",
        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
        **kwargs,
    )
    return ours, sync


def assert_observations_close(ours: dict, theirs: dict) -> None:
    assert ours.keys() == theirs.keys()
    for agent in ours:
        assert ours[agent].dtype == theirs[agent].dtype
        np.testing.assert_allclose(ours[agent], theirs[agent], **TOLERANCE, err_msg=agent)


def compare_steps(env_id: str, num_envs: int, steps: int, **kwargs) -> int:
    """Steps both vector envs of ``env_id`` with the same random actions, asserting equal
    results every step; returns how many episodes ended."""
    ours, sync = vector_pair(env_id, num_envs, **kwargs)
    our_obs, our_infos = ours.reset(seed=5)
    sync_obs, sync_infos = sync.reset(seed=5)
    assert_observations_close(our_obs, sync_obs)
    np.testing.assert_allclose(our_infos["state"], sync_infos["state"], **TOLERANCE)
    ours.action_space.seed(0)
    ended_episodes = 0
    for _ in range(steps):
        actions = ours.action_space.sample()
        our_obs, our_reward, our_term, our_trunc, our_infos = ours.step(actions)
        sync_obs, sync_reward, sync_term, sync_trunc, sync_infos = sync.step(actions)
        assert_observations_close(our_obs, sync_obs)
        np.testing.assert_allclose(our_reward, sync_reward, **TOLERANCE)
        np.testing.assert_array_equal(our_term, sync_term)
        np.testing.assert_array_equal(our_trunc, sync_trunc)
        np.testing.assert_allclose(our_infos["state"], sync_infos["state"], **TOLERANCE)
        ended = our_term | our_trunc
        assert ("final_obs" in our_infos) == ("final_obs" in sync_infos) == ended.any()
        if ended.any():
            np.testing.assert_array_equal(our_infos["_final_obs"], sync_infos["_final_obs"])
            for world in np.flatnonzero(ended):
                assert_observations_close(
                    our_infos["final_obs"][world], sync_infos["final_obs"][world]
                )
            np.testing.assert_allclose(
                our_infos["final_info"]["state"][ended],
                sync_infos["final_info"]["state"][ended],
                **TOLERANCE,
            )
        ended_episodes += int(ended.sum())
    ours.close()
    sync.close()
    return ended_episodes


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_every_id_gives_the_engine_with_the_joint_views_spaces(env_id):
    envs = gymnasium.make_vec(env_id, 2)  # the vector entry point is the default
    assert isinstance(envs, JointVectorEnv) and isinstance(envs, VectorEnv)
    assert envs.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    joint = gymnasium.make(env_id)
    assert envs.single_observation_space == joint.observation_space
    assert envs.single_action_space == joint.action_space
    assert envs.observation_space == batch_space(joint.observation_space, 2)
    assert envs.action_space == batch_space(joint.action_space, 2)
    observations, _ = envs.reset(seed=0)
    assert envs.observation_space.contains(observations)
    observations, rewards, terminated, truncated, _ = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(observations)
    for agent, space in envs.single_observation_space.items():
        assert observations[agent].dtype == space.dtype
    assert rewards.shape == (2,) and rewards.dtype == np.float64
    assert terminated.shape == truncated.shape == (2,)
    assert terminated.dtype == truncated.dtype == np.bool_
    envs.close()
    assert envs.closed
    joint.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_steps_equal_the_sync_vector_env_across_autoresets(env_id):
    ended = compare_steps(env_id, 3, 2 * SHORT_EPISODE + 1, max_cycles=SHORT_EPISODE)
    assert ended >= 6  # every world ended two episodes (the Ant may also fall)


def test_spread_equals_the_sync_vector_env_over_its_25_step_episodes():
    assert compare_steps("mcgd/Spread-v0", 2, 30) == 2


def test_infos_follow_gymnasiums_layout():
    envs = gymnasium.make_vec("mcgd/Tag-Dropout-v0", 2, max_cycles=2)
    _, infos = envs.reset(seed=0)
    assert {"state", "attributes", "shift"} <= infos.keys()
    assert infos["_state"].tolist() == [True, True] and infos["attributes"]["_speed"].all()
    assert infos["shift"].dtype == object and infos["shift"][1]["name"] == "dropout"
    _, rewards, _, truncated, infos = envs.step(envs.action_space.sample())
    assert not truncated.any() and "final_obs" not in infos and "final_info" not in infos
    per_agent = np.stack([infos["rewards"][agent] for agent in envs.engine.possible_agents])
    np.testing.assert_allclose(per_agent.mean(axis=0), rewards, rtol=1e-6)
    assert infos["prey_reward"].shape == (2,) and infos["_prey_reward"].all()
    _, _, _, truncated, infos = envs.step(envs.action_space.sample())
    assert truncated.all()
    assert infos["_final_obs"].all() and infos["_final_info"].all()
    assert infos["final_obs"][0].keys() == envs.single_observation_space.keys()
    assert infos["final_info"]["state"].shape == infos["state"].shape
    assert infos["final_info"]["shift"][0]["name"] == "dropout"


def test_what_a_call_returns_is_never_changed_by_the_env():
    envs = gymnasium.make_vec("mcgd/Spread-v0", 2)
    _, infos = envs.reset(seed=0)
    infos["attributes"]["speed"][:] = 0.0
    step_results = envs.step(envs.action_space.sample())
    kept = copy.deepcopy(step_results)
    assert (step_results[4]["attributes"]["speed"] > 0).all()
    envs.step(envs.action_space.sample())
    np.testing.assert_array_equal(step_results[0]["agent_0"], kept[0]["agent_0"])
    np.testing.assert_array_equal(step_results[1], kept[1])
    np.testing.assert_array_equal(step_results[4]["state"], kept[4]["state"])
    np.testing.assert_array_equal(
        step_results[4]["rewards"]["agent_0"], kept[4]["rewards"]["agent_0"]
    )


def test_bad_calls_are_clear_errors():
    envs = gymnasium.make_vec("mcgd/Spread-v0", 2)
    envs.reset(seed=0)
    with pytest.raises(mcgd_envs.InvalidActionError, match=r"expected \(2, 6\)"):
        envs.step(np.zeros((2, 3, 2), np.float32))
    with pytest.raises(ValueError, match="one int seed"):
        envs.reset(seed=[0, 1])
    with pytest.raises(ValueError, match="no options"):
        envs.reset(options={"reset_mask": np.array([True, False])})
    with pytest.raises(ValueError, match="vectorization_mode='sync'"):
        gymnasium.make_vec("mcgd/Spread-v0", 2, render_mode="rgb_array")


@pytest.mark.parametrize("env_id", ["mcgd/Spread-Dropout-v0", "mcgd/HalfCheetah-2x3-v0"])
@pytest.mark.parametrize("copier", COPIES)
def test_copies_continue_like_the_original(env_id, copier):
    envs = gymnasium.make_vec(env_id, 2)
    envs.reset(seed=1)
    envs.action_space.seed(0)
    actions = [envs.action_space.sample() for _ in range(3)]
    envs.step(actions[0])
    copied = COPIES[copier](envs)
    for action in actions[1:]:
        expected, got = envs.step(action), copied.step(action)
        assert_observations_close(got[0], expected[0])
        np.testing.assert_array_equal(got[1], expected[1])
    assert copied.spec.id == env_id
    copied.close()
    envs.close()


def test_the_vector_env_names_its_autoreset_mode_as_an_attribute():
    from gymnasium.vector import AutoresetMode

    envs = gymnasium.make_vec("mcgd/Spread-v0", num_envs=2)
    assert envs.autoreset_mode is AutoresetMode.SAME_STEP
    assert envs.metadata["autoreset_mode"] is envs.autoreset_mode


def test_a_fresh_process_makes_the_module_prefixed_ids():
    import subprocess
    import sys

    script = (
        "import gymnasium, sys\n"
        "assert 'mcgd_envs' not in sys.modules\n"
        "env = gymnasium.make('mcgd_envs:mcgd/Spread-Dropout-v0')\n"
        "envs = gymnasium.make_vec('mcgd_envs:mcgd/HalfCheetah-2x3-v0', 2)\n"
        "print(type(env.unwrapped).__name__, envs.num_envs)\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["JointEnv", "2"]
