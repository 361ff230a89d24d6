"""``gymnasium.make(id)``: the joint view passes Gymnasium's environment checker."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mcgd_envs  # noqa: F401  (registers the ids)

from .helpers import AGENT_ACTUATORS, ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_joint_view_passes_gymnasiums_env_checker(env_id):
    env = gymnasium.make(env_id)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_joint_action_reaches_every_actuator(env_id):
    env = gymnasium.make(env_id)
    parallel = env.unwrapped.parallel
    env.reset(seed=0)
    action = np.linspace(-0.9, 0.9, env.action_space.shape[0]).astype(np.float32)
    _, reward, terminated, truncated, info = env.step(action)
    agent_actions = action.reshape(len(parallel.possible_agents), -1)
    np.testing.assert_array_equal(
        parallel.data.ctrl[AGENT_ACTUATORS[env_id]], agent_actions.astype(np.float64)
    )
    assert reward == info["rewards"]["agent_0"]
    np.testing.assert_array_equal(info["state"], parallel.state())
