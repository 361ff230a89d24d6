"""``render_mode="rgb_array"``: pictures of the robot where OpenGL works, else a clear error."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.mamujoco.rendering import RenderingUnavailableError

from .helpers import needs_rendering, random_actions


@pytest.mark.parametrize("env_id", ["mcgd/HalfCheetah-2x3-v0", "mcgd/Ant-2x4-v0"])
def test_picture_shows_the_robot_and_follows_it(env_id):
    needs_rendering()
    env = mcgd_envs.make_parallel(env_id, render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8
    # The robot (orange-brown) sits at the centre of the picture: the camera tracks the torso.
    centre = first[40:80, 50:110].astype(int)
    robot_like = (centre[..., 0] > centre[..., 2] + 40).mean()
    assert robot_like > 0.05
    rng = np.random.default_rng(0)
    for _ in range(40):
        env.step(random_actions(env, rng))
        if not env.agents:
            break
    assert not np.array_equal(env.render(), first)
    env.close()


def test_a_copy_of_a_rendering_env_draws_the_same_picture_with_its_own_renderer():
    needs_rendering()
    env = mcgd_envs.make_parallel("mcgd/Ant-2x4-v0", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    env.step(random_actions(env, np.random.default_rng(0)))
    picture = env.render()
    clone = copy.deepcopy(env)
    env.close()  # closes the original's renderer only
    np.testing.assert_array_equal(clone.render(), picture)
    clone.close()


def test_without_a_render_mode_render_warns_and_returns_none():
    env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode='rgb_array'"):
        assert env.render() is None


def test_unsupported_render_mode_is_rejected():
    with pytest.raises(ValueError, match=r"use None or one of \['human', 'rgb_array'\]"):
        mcgd_envs.make_parallel("mcgd/Ant-2x4-v0", render_mode="ansi")


def test_missing_opengl_gives_an_error_naming_the_fix(monkeypatch):
    def no_context(*args, **kwargs):
        raise RuntimeError("an OpenGL platform library has not been loaded")

    monkeypatch.setattr(mujoco, "Renderer", no_context)
    env = mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0", render_mode="rgb_array")
    env.reset(seed=0)
    with pytest.raises(RenderingUnavailableError, match="apt-get install -y libosmesa6") as error:
        env.render()
    assert "MUJOCO_GL=osmesa" in str(error.value)
