"""Every public constructor and step refuses bad arguments with one clear ValueError that names
the argument and the fix, before anything is built or moved."""

from __future__ import annotations

import re

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs import InvalidActionError, UnknownEnvironmentError
from mcgd_envs.sizes import MPE_BYTES_PER_WORLD, available_memory


@pytest.mark.parametrize("env_id", [None, 3, ["mcgd/Spread-v0"]])
def test_an_id_that_is_not_a_string_is_named(env_id) -> None:
    with pytest.raises(UnknownEnvironmentError, match="a string such as 'mcgd/Spread-v0'"):
        mcgd_envs.make_parallel(env_id)


@pytest.mark.parametrize("make", [mcgd_envs.make_parallel, mcgd_envs.make_aec])
def test_a_shift_contradicting_the_id_is_refused_with_the_base_id(make) -> None:
    with pytest.raises(ValueError, match="use 'mcgd/Spread-v0' with shift='attribute'"):
        make("mcgd/Spread-Dropout-v0", shift="attribute")
    with pytest.raises(ValueError, match="cannot take shift=None"):
        make("mcgd/Ant-2x4-AttributeShift-v0", shift=None)


def test_the_shift_an_id_fixes_may_be_repeated() -> None:
    env = mcgd_envs.make_parallel("mcgd/Spread-Dropout-v0", info_format="nested", shift="dropout")
    _, infos = env.reset(seed=0)
    assert infos["agent_0"]["shift"]["name"] == "dropout"


@pytest.mark.parametrize("options", [[1, 2], "agent_0", 5])
def test_shift_options_that_are_not_a_dict_are_refused(options) -> None:
    with pytest.raises(ValueError, match="shift_options must be a dict"):
        mcgd_envs.make_parallel("mcgd/Spread-Dropout-v0", shift_options=options)


def test_an_unknown_shift_option_lists_the_shifts_options() -> None:
    with pytest.raises(ValueError, match=r"no option\(s\) \['bogus'\].*'dropout_step'"):
        mcgd_envs.make_parallel("mcgd/Tag-Dropout-v0", shift_options={"bogus": 1})


@pytest.mark.parametrize(
    ("env_id", "keyword", "shift"),
    [
        ("mcgd/Spread-Dropout-v0", "dropout_step", "dropout"),
        ("mcgd/Ant-2x4-v0", "ranges", "attribute"),
    ],
)
def test_a_shift_option_passed_as_an_env_keyword_names_shift_options(
    env_id, keyword, shift
) -> None:
    with pytest.raises(ValueError, match=f"option of the {shift} shift: pass shift_options="):
        mcgd_envs.make_parallel(env_id, **{keyword: 5})


@pytest.mark.parametrize("build", ["parallel", "aec", "vector"])
def test_an_unknown_env_keyword_is_named(build) -> None:
    makers = {
        "parallel": lambda: mcgd_envs.make_parallel("mcgd/World-v0", speed=2),
        "aec": lambda: mcgd_envs.make_aec("mcgd/HalfCheetah-2x3-v0", speed=2),
        "vector": lambda: mcgd_envs.vector_env("mcgd/Spread-v0", 2, speed=2),
    }
    with pytest.raises(ValueError, match="got an unexpected keyword argument 'speed'; help"):
        makers[build]()
    with pytest.raises(TypeError, match="unexpected keyword argument 'speed'"):  # Python's form
        makers[build]()


@pytest.mark.parametrize("num_envs", [0, -3, 2.5, True, "4", None])
def test_num_envs_must_be_a_positive_integer(num_envs) -> None:
    with pytest.raises(ValueError, match="num_envs must be"):
        mcgd_envs.vector_env("mcgd/Spread-v0", num_envs)


def test_numpy_integers_are_world_counts() -> None:
    assert mcgd_envs.vector_env("mcgd/Spread-v0", np.int64(3)).num_envs == 3


@pytest.mark.parametrize("env_id", ["mcgd/Spread-v0", "mcgd/Ant-4x2-Dropout-v0"])
def test_a_batch_larger_than_memory_is_refused_before_allocating(env_id) -> None:
    with pytest.raises(ValueError, match=r"need about .* GiB of memory .* Ask for at most"):
        mcgd_envs.vector_env(env_id, 10**12)


def test_the_largest_batch_named_is_what_memory_holds() -> None:
    fits = available_memory() // MPE_BYTES_PER_WORLD
    with pytest.raises(ValueError, match="Ask for at most") as error:
        mcgd_envs.vector_env("mcgd/Tag-v0", 4 * fits)
    named = int(re.search(r"at most ([\d,]+) worlds", str(error.value)).group(1).replace(",", ""))
    assert named == pytest.approx(fits, rel=0.05)


@pytest.mark.parametrize("env_id", ["mcgd/Spread-v0", "mcgd/HalfCheetah-2x3-v0"])
@pytest.mark.parametrize("actions", ["abc", None, [0.0, 1.0], np.zeros((2, 3))])
def test_actions_that_are_not_a_dict_are_named_and_move_nothing(env_id, actions) -> None:
    env = mcgd_envs.make_parallel(env_id)
    env.reset(seed=0)
    state = env.state().copy()
    with pytest.raises(InvalidActionError, match="actions must be a dict of agent name"):
        env.step(actions)
    np.testing.assert_array_equal(env.state(), state)


def test_an_agent_action_that_is_not_numeric_names_the_agent() -> None:
    env = mcgd_envs.make_parallel("mcgd/Ant-2x4-v0")
    env.reset(seed=0)
    with pytest.raises(InvalidActionError, match="action of 'agent_1' must be a numeric array"):
        env.step({"agent_0": np.zeros(4), "agent_1": "fast"})


@pytest.mark.parametrize("actions", ["abc", {"agent_0": 1.0}])
def test_batch_actions_that_are_not_numeric_are_named(actions) -> None:
    batch = mcgd_envs.vector_env("mcgd/Tag-v0", 2, seed=0)
    batch.reset()
    with pytest.raises(InvalidActionError, match=r"numeric array of shape \(2, 3, 2\)"):
        batch.step(actions)
