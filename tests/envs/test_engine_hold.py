"""``VectorEnv.step(actions, hold)``: the held worlds stay where they are for the step.

Holding two complementary halves of the worlds on two steps with the same actions moves every
world exactly once: the result equals one ordinary step, and later steps go on equal (step
counters, autoresets and shift plans included). This is what next-step autoreset builds on
(:class:`mcgd_envs.gymnasium_vector.JointVectorEnv`)."""

from __future__ import annotations

import numpy as np
import pytest

import mcgd_envs

CASES = {
    "Tag (a prey that acts)": ("mcgd/Tag-v0", {}),
    "Spread under late dropout": (
        "mcgd/Spread-Dropout-v0",
        {"shift_options": {"severity": 1.5}},
    ),
    "Ant 2x4, two processes": ("mcgd/Ant-2x4-AttributeShift-v0", {"processes": 2}),
}
WORLDS = 4
HELD = np.array([True, False, False, True])  # with two processes, worlds 2-3 are the child's


@pytest.mark.parametrize("case", CASES)
def test_holding_the_halves_in_turn_equals_one_step(case):
    env_id, kwargs = CASES[case]
    held = mcgd_envs.vector_env(env_id, WORLDS, seed=3, max_cycles=3, **kwargs)
    plain = mcgd_envs.vector_env(env_id, WORLDS, seed=3, max_cycles=3, **kwargs)
    held.reset()
    plain.reset()
    rng = np.random.default_rng(0)
    for _ in range(7):  # across two autoresets
        actions = rng.uniform(-1, 1, (WORLDS, len(plain.possible_agents), plain.act_dim))
        before = held.state()
        first = held.step(actions, HELD)
        np.testing.assert_array_equal(held.state()[HELD], before[HELD])
        assert (first[1][HELD] == 0).all() and not (first[2] | first[3])[HELD].any()
        second = held.step(actions, ~HELD)
        expected = plain.step(actions)
        np.testing.assert_array_equal(second[0], expected[0])
        np.testing.assert_array_equal(held.state(), plain.state())
        np.testing.assert_array_equal(first[1] + second[1], expected[1])
        np.testing.assert_array_equal(first[2] | second[2], expected[2])
        np.testing.assert_array_equal(first[3] | second[3], expected[3])
        for name, values in plain.attributes.items():
            np.testing.assert_array_equal(held.attributes[name], values, err_msg=name)
    held.close()
    plain.close()


def test_a_hold_of_another_shape_is_a_clear_error():
    env = mcgd_envs.vector_env("mcgd/Spread-v0", 2, seed=0)
    env.reset()
    with pytest.raises(ValueError, match=r"hold must be a bool array of shape \(2,\)"):
        env.step(np.zeros((2, 3, 2), np.float32), np.array([1, 0]))
