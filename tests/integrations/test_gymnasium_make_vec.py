"""``gymnasium.make_vec(id, B)``: the batched engine behind the joint view's spaces, step for step
what Gymnasium's ``SyncVectorEnv`` of ``gymnasium.make(id)`` returns, in next-step autoreset
(Gymnasium's default) and same-step autoreset (the engine's own), under every Gymnasium vector
wrapper that applies to it."""

from __future__ import annotations

import copy
import pickle

import cloudpickle
import gymnasium
import gymnasium.wrappers.vector as vector_wrappers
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


MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)


def vector_pair(
    env_id: str, num_envs: int, mode: AutoresetMode, **kwargs
) -> tuple[VectorEnv, VectorEnv]:
    """``make_vec(env_id, num_envs)`` with the vector entry point, and with ``"sync"``, both
    in autoreset ``mode``."""
    ours = gymnasium.make_vec(env_id, num_envs, "vector_entry_point", autoreset_mode=mode, **kwargs)
    sync = gymnasium.make_vec(
        env_id, num_envs, "sync", vector_kwargs={"autoreset_mode": mode}, **kwargs
    )
    return ours, sync


def assert_observations_close(ours: dict, theirs: dict) -> None:
    assert ours.keys() == theirs.keys()
    for agent in ours:
        assert ours[agent].dtype == theirs[agent].dtype
        np.testing.assert_allclose(ours[agent], theirs[agent], **TOLERANCE, err_msg=agent)


def compare_steps(env_id: str, num_envs: int, steps: int, mode: AutoresetMode, **kwargs) -> int:
    """Steps both vector envs of ``env_id`` with the same random actions, asserting equal
    results every step; returns how many episodes ended."""
    ours, sync = vector_pair(env_id, num_envs, mode, **kwargs)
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
        same_step_end = mode is AutoresetMode.SAME_STEP and ended.any()
        assert ("final_obs" in our_infos) == ("final_obs" in sync_infos) == same_step_end
        if same_step_end:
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
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP  # Gymnasium's default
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


@pytest.mark.parametrize("mode", MODES, ids=lambda mode: mode.value)
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_steps_equal_the_sync_vector_env_across_autoresets(env_id, mode):
    ended = compare_steps(env_id, 3, 2 * SHORT_EPISODE + 2, mode, max_cycles=SHORT_EPISODE)
    assert ended >= 6  # every world ended two episodes (the Ant may also fall)


@pytest.mark.parametrize("mode", MODES, ids=lambda mode: mode.value)
def test_spread_equals_the_sync_vector_env_over_its_25_step_episodes(mode):
    assert compare_steps("mcgd/Spread-v0", 2, 30, mode) == 2


def test_next_step_autoreset_returns_the_last_observation_then_the_next_episode():
    envs = gymnasium.make_vec("mcgd/Spread-Dropout-v0", 2, max_cycles=2)
    same = gymnasium.make_vec("mcgd/Spread-Dropout-v0", 2, max_cycles=2, autoreset_mode="SameStep")
    envs.reset(seed=3)
    same.reset(seed=3)
    actions = envs.action_space.sample()
    envs.step(actions)
    same.step(actions)
    last_obs, _, _, truncated, infos = envs.step(actions)
    next_obs, _, _, _, same_infos = same.step(actions)
    assert truncated.all() and "final_obs" not in infos
    assert_observations_close(
        last_obs,
        {a: np.stack([same_infos["final_obs"][world][a] for world in range(2)]) for a in last_obs},
    )
    shift_keys = [key for key in infos if key.startswith("shift/")]
    assert "shift/dropout_agent_index" in shift_keys
    for key in ["state", *shift_keys]:  # the ended episode's
        np.testing.assert_array_equal(infos[key], same_infos["final_info"][key], err_msg=key)
    first_obs, rewards, terminated, truncated, infos = envs.step(np.ones_like(actions))
    assert_observations_close(first_obs, next_obs)  # the action is ignored
    assert (rewards == 0).all() and not terminated.any() and not truncated.any()
    for key in shift_keys:  # the next episode's
        np.testing.assert_array_equal(infos[key], same_infos[key], err_msg=key)


@pytest.mark.parametrize("env_id", ["mcgd/Tag-Dropout-v0", "mcgd/Ant-4x2-AttributeShift-v0"])
def test_the_default_infos_hold_the_same_numeric_keys_at_reset_and_every_step(env_id):
    envs = gymnasium.make_vec(env_id, 2, max_cycles=2, autoreset_mode="SameStep")
    joint = gymnasium.make(env_id)
    _, joint_info = joint.reset(seed=0)
    _, infos = envs.reset(seed=0)
    keys = {key for key in infos if not key.startswith("_")}
    per_agent = {key for info in joint_info["agents"].values() for key in info}
    agents = envs.engine.possible_agents
    assert keys == {"state", *per_agent, *(f"rewards/{agent}" for agent in agents)}
    for key in keys:
        assert isinstance(infos[key], np.ndarray) and infos[key].dtype != object, key
        assert infos[f"_{key}"].all() and len(infos[key]) == 2
    np.testing.assert_array_equal(
        infos["attributes/" + next(iter(envs.engine.attributes))][0],
        joint_info["agents"][agents[0]]["attributes/" + next(iter(envs.engine.attributes))],
    )
    for _ in range(2):
        _, _, _, truncated, step_infos = envs.step(envs.action_space.sample())
        assert {key for key in step_infos if not key.startswith("_")} - {
            "final_obs",
            "final_info",
        } == keys
        for key in keys:
            assert step_infos[key].shape == infos[key].shape, key
            assert step_infos[key].dtype == infos[key].dtype, key
    assert truncated.all()
    assert set(step_infos["final_info"]) - {"_state"} >= {"state", "shift/from_step"}
    joint.close()
    envs.close()


def test_the_nested_infos_follow_gymnasiums_layout():
    envs = gymnasium.make_vec(
        "mcgd/Tag-Dropout-v0", 2, max_cycles=2, autoreset_mode="SameStep", info_format="nested"
    )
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
    envs = gymnasium.make_vec("mcgd/Spread-AttributeShift-v0", 2)
    _, infos = envs.reset(seed=0)
    infos["attributes/speed"][:] = 0.0
    infos["shift/dropout_agent_index"][:] = 7
    step_results = envs.step(envs.action_space.sample())
    kept = copy.deepcopy(step_results)
    assert (step_results[4]["attributes/speed"] > 0).all()
    assert (step_results[4]["shift/dropout_agent_index"] == -1).all()
    envs.step(envs.action_space.sample())
    np.testing.assert_array_equal(step_results[0]["agent_0"], kept[0]["agent_0"])
    np.testing.assert_array_equal(step_results[1], kept[1])
    np.testing.assert_array_equal(step_results[4]["state"], kept[4]["state"])
    np.testing.assert_array_equal(step_results[4]["rewards/agent_0"], kept[4]["rewards/agent_0"])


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


@pytest.mark.parametrize("mode", MODES, ids=lambda mode: mode.value)
def test_the_vector_env_names_its_autoreset_mode_as_an_attribute(mode):
    envs = gymnasium.make_vec("mcgd/Spread-v0", num_envs=2, autoreset_mode=mode.value)
    assert envs.autoreset_mode is mode
    assert envs.metadata["autoreset_mode"] is envs.autoreset_mode
    assert JointVectorEnv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP


def test_an_autoreset_mode_the_engine_cannot_offer_is_a_clear_error():
    with pytest.raises(ValueError, match=r"AutoresetMode.NEXT_STEP \('NextStep'\), "):
        gymnasium.make_vec("mcgd/Spread-v0", 2, autoreset_mode=AutoresetMode.DISABLED)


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


def _flat(envs: VectorEnv) -> VectorEnv:
    return vector_wrappers.FlattenObservation(envs)


VECTOR_WRAPPERS = {
    "VectorizeTransformObservation": lambda envs: vector_wrappers.VectorizeTransformObservation(
        _flat(envs),
        gymnasium.wrappers.TransformObservation,
        func=lambda obs: 2 * obs,
        observation_space=None,
    ),
    "VectorizeTransformAction": lambda envs: vector_wrappers.VectorizeTransformAction(
        envs,
        gymnasium.wrappers.TransformAction,
        func=lambda action: 0.5 * action,
        action_space=None,
    ),
    "VectorizeTransformReward": lambda envs: vector_wrappers.VectorizeTransformReward(
        envs, gymnasium.wrappers.TransformReward, func=lambda reward: 2 * reward
    ),
    "DictInfoToList": vector_wrappers.DictInfoToList,
    "TransformObservation": lambda envs: vector_wrappers.TransformObservation(
        _flat(envs), lambda obs: 2 * obs
    ),
    "FilterObservation": lambda envs: vector_wrappers.FilterObservation(envs, ["agent_0"]),
    "FlattenObservation": _flat,
    "ReshapeObservation": lambda envs: vector_wrappers.ReshapeObservation(_flat(envs), (3, 18)),
    "DtypeObservation": lambda envs: vector_wrappers.DtypeObservation(_flat(envs), np.float64),
    "NormalizeObservation": lambda envs: vector_wrappers.NormalizeObservation(_flat(envs)),
    "TransformAction": lambda envs: vector_wrappers.TransformAction(envs, lambda a: 0.5 * a),
    "ClipAction": vector_wrappers.ClipAction,
    "RescaleAction": lambda envs: vector_wrappers.RescaleAction(
        envs, np.float32(-2.0), np.float32(2.0)
    ),
    "TransformReward": lambda envs: vector_wrappers.TransformReward(envs, lambda r: 2 * r),
    "ClipReward": lambda envs: vector_wrappers.ClipReward(envs, -1.0, 1.0),
    "NormalizeReward": vector_wrappers.NormalizeReward,
    "RecordEpisodeStatistics": vector_wrappers.RecordEpisodeStatistics,
}
"""Every vector wrapper of ``gymnasium.wrappers.vector`` that applies to these tasks, over
the Dict observations or their flattened form (the conversions to torch tensors are tested
below, where array-api-compat is installed). Left out: the image wrappers (Grayscale, Resize),
the rendering ones (RecordVideo, HumanRendering: the engine does not render; use
``vectorization_mode="sync"``), RescaleObservation (the observations are unbounded) and the
conversions to jax (JaxToNumpy, JaxToTorch: jax is not a dependency of the suite)."""


@pytest.mark.parametrize("name", VECTOR_WRAPPERS)
def test_every_gymnasium_vector_wrapper_runs_across_autoresets(name):
    assert set(VECTOR_WRAPPERS) < set(vector_wrappers.__all__)
    envs = VECTOR_WRAPPERS[name](gymnasium.make_vec("mcgd/Spread-v0", 3, max_cycles=3))
    observations, _ = envs.reset(seed=0)
    assert envs.observation_space.contains(observations)
    envs.action_space.seed(0)
    ended = 0
    for _ in range(8):
        observations, rewards, terminated, truncated, infos = envs.step(envs.action_space.sample())
        assert envs.observation_space.contains(observations) and rewards.shape == (3,)
        ended += int((terminated | truncated).sum())
    assert ended == 6  # two episodes of every world, each followed by its reset step
    if name == "RecordEpisodeStatistics":
        assert len(envs.return_queue) == 6 and set(envs.length_queue) == {3}
    envs.close()


@pytest.mark.parametrize("name", ["NumpyToTorch", "ArrayConversion"])
def test_the_torch_conversion_wrappers_run_across_autoresets(name):
    pytest.importorskip(
        "array_api_compat",
        reason="Gymnasium's array conversions need array-api-compat: pip install -e "
        "'.[clients]' in the checkout",
    )
    torch = pytest.importorskip("torch")
    flat = _flat(gymnasium.make_vec("mcgd/Spread-v0", 3, max_cycles=3))
    if name == "NumpyToTorch":
        envs = vector_wrappers.NumpyToTorch(flat)
    else:
        envs = vector_wrappers.ArrayConversion(flat, env_xp=np, target_xp=torch)
    observations, _ = envs.reset(seed=0)
    assert isinstance(observations, torch.Tensor) and observations.shape == (3, 54)
    envs.action_space.seed(0)
    ended = 0
    for _ in range(8):
        action = torch.as_tensor(envs.action_space.sample())
        observations, rewards, terminated, truncated, _ = envs.step(action)
        assert isinstance(rewards, torch.Tensor) and observations.shape == (3, 54)
        ended += int((terminated | truncated).sum())
    assert ended == 6


@pytest.mark.parametrize(
    "env_id", ["mcgd/Spread-Dropout-v0", "mcgd/HalfCheetah-2x3-AttributeShift-v0"]
)
def test_each_worlds_flat_infos_are_its_twin_envs_across_autoresets(env_id):
    envs = gymnasium.make_vec(env_id, 3, max_cycles=3, autoreset_mode="SameStep")
    twins = [mcgd_envs.make_parallel(env_id, max_cycles=3) for _ in range(3)]
    agents = envs.engine.possible_agents
    _, infos = envs.reset(seed=2)
    twin_infos = [twin.reset(seed=2 + world)[1][agents[0]] for world, twin in enumerate(twins)]
    envs.action_space.seed(0)
    for _ in range(7):  # across two autoresets
        for world, expected in enumerate(twin_infos):
            for key, value in expected.items():
                np.testing.assert_allclose(infos[key][world], value, rtol=1e-6, err_msg=key)
        actions = envs.action_space.sample()
        *_, infos = envs.step(actions)
        per_agent = actions.reshape(3, len(agents), -1)
        for world, twin in enumerate(twins):
            *_, truncations, step_infos = twin.step(dict(zip(agents, per_agent[world])))
            twin_infos[world] = step_infos[agents[0]]
            if truncations[agents[0]]:
                twin_infos[world] = twin.reset()[1][agents[0]]
