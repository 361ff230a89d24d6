"""Shift options are checked, never coerced: a dropout after the episode's last step (which would
score the dropout column as the standard world), a fractional step, a string where a list of
agents belongs, or a range that is not two finite numbers is one ValueError when the env is
made."""

from __future__ import annotations

import math

import pytest

import mcgd_envs


def make_both(env_id: str, shift: str, options: dict):
    """Builds the parallel env and a two-world vector env with ``options`` (both must refuse)."""
    mcgd_envs.make_parallel(env_id, shift=shift, shift_options=options)
    mcgd_envs.vector_env(env_id, 2, shift=shift, shift_options=options)


@pytest.mark.parametrize(
    ("env_id", "last_step"), [("mcgd/Spread-v0", 24), ("mcgd/HalfCheetah-2x3-v0", 999)]
)
@pytest.mark.parametrize("steps", ["single", "range"])
def test_a_dropout_after_the_last_step_is_refused(env_id, last_step, steps):
    late = last_step + 1
    options = {"dropout_step": late if steps == "single" else (0, late)}
    with pytest.raises(ValueError, match=f"dropout_step {late} is past the episode's last step"):
        make_both(env_id, "dropout", options)
    make_both(env_id, "dropout", {"dropout_step": last_step})  # the last step itself is fine


@pytest.mark.parametrize("step", [2.5, "3", True, (1, 2, 3), (1.0, 5)])
def test_a_dropout_step_must_be_whole_steps(step):
    with pytest.raises(ValueError, match="dropout_step must be a whole step or a pair"):
        make_both("mcgd/Spread-v0", "dropout", {"dropout_step": step})


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"agents": "some"}, "agents must be 'one', 'all' or a list of agent names"),
        ({"agents": [0, 1]}, "agents must be 'one', 'all' or a list of agent names"),
        ({"resample": "no"}, "resample must be true or false"),
        ({"ranges": {"speed": [0.3, "x"]}}, "must be a pair of numbers"),
        ({"ranges": {"speed": [0.3]}}, "must be a pair of numbers"),
        ({"ranges": {"speed": [0.3, math.inf]}}, r"0 <= low <= high \(finite\)"),
        ({"ranges": {"speed": [math.nan, 1.0]}}, r"0 <= low <= high \(finite\)"),
    ],
)
def test_attribute_options_are_checked_not_coerced(options, message):
    with pytest.raises(ValueError, match=message):
        make_both("mcgd/Spread-v0", "attribute", options)
