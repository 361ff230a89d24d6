"""``info_format="flat"``: flat numeric infos, one layout per task at reset and every step."""

import copy
import doctest

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test

import mcgd_envs
from mcgd_envs import info_formats
from mcgd_envs.info_formats import SHIFT_NAMES, FlatInfoLayout
from mcgd_envs.mpe import spread_v0

ALL_IDS = mcgd_envs.registered_ids()
BASE_IDS = [env_id for env_id in ALL_IDS if not mcgd_envs.spec(env_id).kwargs]


def _layout(infos: dict) -> dict:
    """key -> (dtype, shape) of one agent's flat infos; every value must be a numpy array."""
    assert all(isinstance(value, np.ndarray) for value in infos.values()), infos
    return {key: (value.dtype.str, value.shape) for key, value in infos.items()}


def _random_actions(env, rng: np.random.Generator) -> dict:
    return {
        agent: rng.uniform(-1, 1, env.action_space(agent).shape).astype(np.float32)
        for agent in env.agents
    }


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_flat_infos_keep_one_layout_from_reset_through_steps(env_id):
    env = mcgd_envs.make_parallel(env_id, info_format="flat")
    _, infos = env.reset(seed=0)
    layout = _layout(infos[env.possible_agents[0]])
    rng = np.random.default_rng(0)
    for _ in range(3):
        *_, infos = env.step(_random_actions(env, rng))
        for agent in env.possible_agents:
            assert _layout(infos[agent]) == layout


@pytest.mark.parametrize("base_id", BASE_IDS)
def test_every_shift_of_a_task_has_the_keys_of_the_unshifted_task(base_id):
    layouts = []
    for env_id in [base_id, *(i for i in ALL_IDS if i != base_id and i.startswith(base_id[:-3]))]:
        env = mcgd_envs.make_parallel(env_id, info_format="flat")
        _, infos = env.reset(seed=1)
        layouts.append(_layout(infos[env.possible_agents[0]]))
    assert len(layouts) == 3
    assert layouts[1] == layouts[0] and layouts[2] == layouts[0]


def test_unshifted_worlds_carry_neutral_shift_values():
    env = mcgd_envs.make_parallel("mcgd/Ant-2x4-v0", info_format="flat")
    _, infos = env.reset(seed=0)
    flat = infos["agent_0"]
    assert SHIFT_NAMES[int(flat["shift/name_index"])] == "none"
    for key in ("from_step", "dropout_agent_index", "dropout_joint_index", "dropout_step"):
        assert int(flat[f"shift/{key}"]) == -1
    np.testing.assert_array_equal(flat["shift/power_agents"], [False, False])
    np.testing.assert_array_equal(flat["attributes/power"], [1.0, 1.0])


@pytest.mark.parametrize("env_id", ["mcgd/Spread-Dropout-v0", "mcgd/HalfCheetah-2x3-Dropout-v0"])
def test_dropout_indices_name_the_agent_and_joint_of_the_nested_report(env_id):
    nested = mcgd_envs.make_parallel(
        env_id, info_format="nested", shift_options={"dropout_step": (2, 6)}
    )
    flat = mcgd_envs.make_parallel(
        env_id, info_format="flat", shift_options={"dropout_step": (2, 6)}
    )
    for seed in range(4):
        _, nested_infos = nested.reset(seed=seed)
        _, flat_infos = flat.reset(seed=seed)
        report = nested_infos[nested.possible_agents[0]]["shift"]
        values = flat_infos[flat.possible_agents[0]]
        agent = flat.possible_agents[int(values["shift/dropout_agent_index"])]
        assert agent == report["dropout_agent"]
        assert SHIFT_NAMES[int(values["shift/name_index"])] == "dropout"
        assert int(values["shift/dropout_step"]) == report["dropout_step"]
        assert 2 <= int(values["shift/from_step"]) <= 6
        if "dropout_joint" in report:
            joint = flat.unwrapped.agent_joints[agent][int(values["shift/dropout_joint_index"])]
            assert joint == report["dropout_joint"]


def test_attribute_shift_masks_mark_the_agents_whose_speed_was_redrawn():
    nested = mcgd_envs.make_parallel("mcgd/Tag-AttributeShift-v0", info_format="nested")
    flat = mcgd_envs.make_parallel("mcgd/Tag-AttributeShift-v0", info_format="flat")
    for seed in range(4):
        _, nested_infos = nested.reset(seed=seed)
        _, flat_infos = flat.reset(seed=seed)
        chosen = nested_infos["predator_0"]["shift"]["speed_agents"]
        mask = flat_infos["predator_0"]["shift/speed_agents"]
        assert [flat.possible_agents[i] for i in np.flatnonzero(mask)] == chosen
        assert mask.sum() == 1
        np.testing.assert_array_equal(
            flat_infos["predator_0"]["attributes/speed"],
            nested_infos["predator_0"]["attributes"]["speed"],
        )


def test_prey_reward_is_zero_at_reset_and_the_steps_value_after_a_step():
    nested = mcgd_envs.make_parallel("mcgd/World-v0")
    flat = mcgd_envs.make_parallel("mcgd/World-v0", info_format="flat")
    _, infos = flat.reset(seed=3)
    nested.reset(seed=3)
    assert float(infos["predator_0"]["prey_reward"]) == 0.0
    actions = _random_actions(flat, np.random.default_rng(1))
    *_, nested_infos = nested.step(actions)
    *_, flat_infos = flat.step(actions)
    prey_reward = nested_infos["predator_0"]["prey_reward"]
    assert prey_reward != 0.0
    assert float(flat_infos["predator_0"]["prey_reward"]) == prey_reward


def test_flat_infos_do_not_change_the_trajectory():
    nested = mcgd_envs.make_parallel("mcgd/Spread-Dropout-v0")
    flat = mcgd_envs.make_parallel("mcgd/Spread-Dropout-v0", info_format="flat")
    nested_obs, _ = nested.reset(seed=7)
    flat_obs, _ = flat.reset(seed=7)
    rng = np.random.default_rng(2)
    for _ in range(5):
        actions = _random_actions(nested, rng)
        nested_obs, nested_rewards, *_ = nested.step(actions)
        flat_obs, flat_rewards, *_ = flat.step(actions)
        assert flat_rewards == nested_rewards
    for agent in nested.possible_agents:
        np.testing.assert_array_equal(flat_obs[agent], nested_obs[agent])


def test_every_face_takes_the_keyword():
    aec = mcgd_envs.make_aec("mcgd/Tag-Dropout-v0", info_format="flat")
    aec.reset(seed=0)
    assert int(aec.infos["predator_1"]["shift/name_index"]) == SHIFT_NAMES.index("dropout")
    joint = gymnasium.make("mcgd/HalfCheetah-2x3-Dropout-v0", info_format="flat")
    _, info = joint.reset(seed=0)
    assert info["agents"]["agent_0"]["shift/dropout_joint_index"].shape == ()
    assert info["rewards"] == {"agent_0": 0.0, "agent_1": 0.0}


@pytest.mark.parametrize(
    "make",
    [
        mcgd_envs.make_parallel,
        lambda env_id, **kwargs: mcgd_envs.make_aec(env_id, **kwargs),
        lambda env_id, **kwargs: spread_v0.parallel_env(shift="dropout", **kwargs),
        lambda env_id, **kwargs: gymnasium.make(env_id, **kwargs),
    ],
    ids=["make_parallel", "make_aec", "task module", "gymnasium.make"],
)
def test_the_default_infos_are_flat_and_the_nested_report_is_a_keyword_away(make):
    default = make("mcgd/Spread-Dropout-v0")
    nested = make("mcgd/Spread-Dropout-v0", info_format="nested")
    default_infos, nested_infos = (_agent_infos(env) for env in (default, nested))
    assert all(isinstance(value, np.ndarray) for value in default_infos.values())
    assert default_infos["shift/name_index"] == SHIFT_NAMES.index("dropout")
    assert set(nested_infos) == {"attributes", "shift"}
    assert isinstance(nested_infos["shift"]["dropout_agent"], str)


def _agent_infos(env) -> dict:
    """``agent_0``'s infos after ``reset(seed=0)`` of a parallel, AEC or joint env."""
    if isinstance(env, gymnasium.Env):
        return env.reset(seed=0)[1]["agents"]["agent_0"]
    if hasattr(env, "last"):
        env.reset(seed=0)
        return env.infos["agent_0"]
    return env.reset(seed=0)[1]["agent_0"]


@pytest.mark.parametrize("make", [mcgd_envs.make_parallel, mcgd_envs.make_aec, gymnasium.make])
def test_an_unknown_info_format_is_a_one_line_error_naming_the_formats(make):
    with pytest.raises(ValueError, match=r"^info_format must be one of 'flat', 'nested', got 'x'"):
        make("mcgd/Spread-v0", info_format="x")


def test_an_info_entry_without_a_flat_form_is_refused():
    layout = FlatInfoLayout(("a", "b"), {"speed": (2,)}, None, {})
    with pytest.raises(ValueError, match=r"\['colour'\] have no flat form"):
        layout.flatten({"attributes": {"speed": np.ones(2)}, "colour": "red"})
    with pytest.raises(ValueError, match=r"\['pattern'\] have no flat form"):
        layout.flat_shift({"name": "dropout", "pattern": "stripes"})


def test_joint_view_reset_infos_have_the_structure_of_step_infos():
    env = gymnasium.make("mcgd/Tag-Dropout-v0")
    _, reset_info = env.reset(seed=0)
    *_, step_info = env.step(env.action_space.sample())

    def structure(value):
        if isinstance(value, dict):
            return {key: structure(item) for key, item in value.items()}
        return np.shape(value)

    assert structure(reset_info) == structure(step_info)
    assert reset_info["rewards"] == dict.fromkeys(["predator_0", "predator_1", "predator_2"], 0.0)
    assert reset_info["agents"]["predator_0"]["prey_reward"] == 0.0


@pytest.mark.parametrize("env_id", ["mcgd/World-AttributeShift-v0", "mcgd/Ant-4x2-Dropout-v0"])
@pytest.mark.filterwarnings("ignore::UserWarning")  # the checkers' warnings of infinite bounds
def test_flat_faces_pass_the_api_checks(env_id):
    parallel_api_test(mcgd_envs.make_parallel(env_id, info_format="flat"), num_cycles=20)
    api_test(mcgd_envs.make_aec(env_id, info_format="flat"), num_cycles=10)
    check_env(gymnasium.make(env_id, info_format="flat").unwrapped, skip_render_check=True)


def test_a_copied_flat_env_steps_like_the_original():
    env = mcgd_envs.make_parallel("mcgd/Tag-Dropout-v0", info_format="flat")
    env.reset(seed=2)
    twin = copy.deepcopy(env)
    actions = _random_actions(env, np.random.default_rng(0))
    *_, infos = env.step(actions)
    *_, twin_infos = twin.step(actions)
    for key, value in infos["predator_0"].items():
        np.testing.assert_array_equal(twin_infos["predator_0"][key], value)


def test_the_module_example_holds():
    result = doctest.testmod(info_formats, raise_on_error=False)
    assert result.attempted > 0 and result.failed == 0
