"""Step-for-step equality with Gymnasium-Robotics' ``mamujoco_v1`` (the reference MaMuJoCo)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import mcgd_envs

from .helpers import ENV_IDS, REFERENCE_CONFIGS, random_actions

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # gymnasium_robotics warns about Adroit versions on import
    from gymnasium_robotics import mamujoco_v1

TOLERANCE = 1e-8
COMPARED_STEPS = 1000


def assert_observations_close(ours: dict, reference: dict) -> None:
    assert list(ours) == list(reference)
    for agent, observation in reference.items():
        assert ours[agent].dtype == observation.dtype == np.float64
        np.testing.assert_allclose(ours[agent], observation, rtol=0, atol=TOLERANCE)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spaces_match_the_reference(env_id):
    ours = mcgd_envs.make_parallel(env_id)
    reference = mamujoco_v1.parallel_env(*REFERENCE_CONFIGS[env_id])
    assert ours.possible_agents == reference.possible_agents
    for agent in ours.possible_agents:
        assert ours.observation_space(agent) == reference.observation_space(agent)
        assert ours.action_space(agent) == reference.action_space(agent)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_1000_random_steps_match_the_reference(env_id):
    """Same seeds, same actions: same observations, state, rewards, terminations, truncations.

    Episodes that end (Ant falls over or jumps: terminated; 1000 steps: truncated) are reset
    in both with a new seed, until 1000 steps have been compared.
    """
    ours = mcgd_envs.make_parallel(env_id)
    reference = mamujoco_v1.parallel_env(*REFERENCE_CONFIGS[env_id])
    rng = np.random.default_rng(7)
    seed, terminations, truncations = 11, 0, 0
    assert_observations_close(ours.reset(seed=seed)[0], reference.reset(seed=seed)[0])
    for _ in range(COMPARED_STEPS):
        actions = random_actions(ours, rng)
        observations, rewards, terminated, truncated, _ = ours.step(actions)
        ref_observations, ref_rewards, ref_terminated, ref_truncated, _ = reference.step(actions)
        assert_observations_close(observations, ref_observations)
        np.testing.assert_allclose(ours.state(), reference.state(), rtol=0, atol=TOLERANCE)
        for agent in ours.possible_agents:
            assert abs(rewards[agent] - ref_rewards[agent]) <= TOLERANCE
        assert terminated == ref_terminated and truncated == ref_truncated
        assert ours.agents == reference.agents
        if not ours.agents:
            terminations += any(terminated.values())
            truncations += any(truncated.values())
            seed += 1
            assert_observations_close(ours.reset(seed=seed)[0], reference.reset(seed=seed)[0])
    if env_id.startswith("mcgd/Ant"):
        assert terminations >= 3  # the termination path was compared, several times
    else:
        assert (terminations, truncations) == (0, 1)  # one full 1000-step episode
