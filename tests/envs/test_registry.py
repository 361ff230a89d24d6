"""The id registry: unknown ids, shift keywords, and the `mcgd envs` listing."""

import pytest

import mcgd_envs
from mcgd_agent.commands.cli import main
from mcgd_envs.wrappers import ShiftedVectorEnv, ShiftWrapper


def test_unknown_id_names_the_closest_ids():
    with pytest.raises(mcgd_envs.UnknownEnvironmentError, match="Did you mean 'mcgd/Spread-v0'"):
        mcgd_envs.make_parallel("mcgd/Sprad-v0")


def test_shift_keyword_and_shifted_ids_build_the_same_wrapper():
    by_keyword = mcgd_envs.make_parallel("mcgd/Tag-v0", info_format="nested", shift="dropout")
    by_id = mcgd_envs.make_parallel("mcgd/Tag-Dropout-v0", info_format="nested")
    assert isinstance(by_keyword, ShiftWrapper) and isinstance(by_id, ShiftWrapper)
    assert by_keyword.rule.name == by_id.rule.name == "dropout"
    assert isinstance(mcgd_envs.vector_env("mcgd/Tag-v0", 2, shift="attribute"), ShiftedVectorEnv)
    assert not isinstance(
        mcgd_envs.make_parallel("mcgd/Tag-v0", info_format="nested", shift="none"), ShiftWrapper
    )


def test_shift_options_without_a_shift_are_an_error():
    with pytest.raises(ValueError, match="without a shift"):
        mcgd_envs.make_parallel("mcgd/Spread-v0", shift_options={"agent": "agent_0"})


def test_unknown_shift_is_an_error():
    with pytest.raises(ValueError, match="unknown shift 'wind'"):
        mcgd_envs.make_parallel("mcgd/Spread-v0", shift="wind")


def test_vector_env_needs_at_least_one_world():
    with pytest.raises(ValueError, match="num_envs must be at least 1"):
        mcgd_envs.vector_env("mcgd/Spread-v0", 0)


def test_mcgd_envs_lists_every_id_with_spaces(capsys):
    assert main(["envs"]) == 0
    listing = capsys.readouterr().out
    for env_id in mcgd_envs.registered_ids():
        assert env_id in listing
    assert "observation (18,) float32" in listing
    assert len(mcgd_envs.registered_ids()) == 18
