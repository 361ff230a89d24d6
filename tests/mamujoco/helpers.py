"""Shared tables and helpers of the multi-agent MuJoCo tests."""

from __future__ import annotations

import numpy as np

from mcgd_envs.mamujoco import ant_2x4_v0, ant_4x2_v0, halfcheetah_2x3_v0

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
