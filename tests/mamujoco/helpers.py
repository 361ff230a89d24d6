"""Shared tables and helpers of the multi-agent MuJoCo tests."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.mamujoco import ant_2x4_v0, ant_4x2_v0, halfcheetah_2x3_v0
from mcgd_envs.mamujoco.rendering import RenderingUnavailableError

MODULES = [halfcheetah_2x3_v0, ant_2x4_v0, ant_4x2_v0]
ENV_IDS = ["mcgd/HalfCheetah-2x3-v0", "mcgd/Ant-2x4-v0", "mcgd/Ant-4x2-v0"]
AGENT_ACTUATORS = {  # id -> per agent, the actuators its action drives (REFERENCE.md section 2)
    "mcgd/HalfCheetah-2x3-v0": [[0, 1, 2], [3, 4, 5]],
    "mcgd/Ant-2x4-v0": [[2, 3, 4, 5], [6, 7, 0, 1]],
    "mcgd/Ant-4x2-v0": [[2, 3], [4, 5], [6, 7], [0, 1]],
}
REFERENCE_CONFIGS = {  # id -> gymnasium_robotics.mamujoco_v1 (scenario, agent_conf)
    "mcgd/HalfCheetah-2x3-v0": ("HalfCheetah", "2x3"),
    "mcgd/Ant-2x4-v0": ("Ant", "2x4"),
    "mcgd/Ant-4x2-v0": ("Ant", "4x2"),
}


def random_actions(env, rng: np.random.Generator, low: float = -1.0, high: float = 1.0) -> dict:
    """``float32`` actions drawn uniformly in ``[low, high)`` for every live agent."""
    return {
        agent: rng.uniform(low, high, env.action_space(agent).shape).astype(np.float32)
        for agent in env.agents
    }


def stacked(observations: dict, agents) -> np.ndarray:
    """A PettingZoo observation dict as one ``(N, obs_dim)`` array in ``agents`` order."""
    return np.stack([observations[agent] for agent in agents])


@functools.cache
def rendering_unavailable_reason() -> str | None:
    """``None`` where MuJoCo can render off-screen, else the error naming the fix."""
    env = mcgd_envs.make_parallel(
        "mcgd/HalfCheetah-2x3-v0", render_mode="rgb_array", width=8, height=8
    )
    env.reset(seed=0)
    try:
        env.render()
    except RenderingUnavailableError as error:
        return str(error)
    finally:
        env.close()
    return None


def needs_rendering():
    """Skips the calling test, with the fix, where MuJoCo cannot render off-screen."""
    reason = rendering_unavailable_reason()
    if reason is not None:
        pytest.skip(reason)
