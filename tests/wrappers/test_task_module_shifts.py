"""The task modules' own constructors take the shifts as the registered ids do, so PettingZoo's
module-based clients and tests reach the shifted worlds."""

import importlib

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test

import mcgd_envs

MODULES = {
    "mcgd/Spread-v0": "mcgd_envs.mpe.spread_v0",
    "mcgd/Tag-v0": "mcgd_envs.mpe.tag_v0",
    "mcgd/World-v0": "mcgd_envs.mpe.world_v0",
    "mcgd/HalfCheetah-2x3-v0": "mcgd_envs.mamujoco.halfcheetah_2x3_v0",
    "mcgd/Ant-2x4-v0": "mcgd_envs.mamujoco.ant_2x4_v0",
    "mcgd/Ant-4x2-v0": "mcgd_envs.mamujoco.ant_4x2_v0",
}


def rollout(env, steps=12):
    observations, _ = env.reset(seed=7)
    rng = np.random.default_rng(0)
    record = [np.stack([observations[a] for a in env.agents])]
    for _ in range(steps):
        actions = {
            a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents
        }
        observations, rewards, *_ = env.step(actions)
        record.append(np.stack([observations[a] for a in observations]))
    return record


@pytest.mark.parametrize("shift", ["attribute", "dropout"])
@pytest.mark.parametrize("env_id", list(MODULES))
def test_a_module_shifted_world_is_the_registered_shifted_world(env_id, shift):
    module = importlib.import_module(MODULES[env_id])
    options = {"severity": 2}
    by_module = rollout(module.parallel_env(shift=shift, shift_options=options))
    by_id = rollout(mcgd_envs.make_parallel(env_id, shift=shift, shift_options=options))
    for a, b in zip(by_module, by_id):
        np.testing.assert_array_equal(a, b)
    plain = rollout(module.parallel_env())
    assert any(not np.array_equal(a, b) for a, b in zip(plain, by_module))


@pytest.mark.parametrize("env_id", ["mcgd/Spread-v0", "mcgd/Ant-4x2-v0"])
def test_shifted_module_envs_pass_pettingzoos_api_tests(env_id):
    module = importlib.import_module(MODULES[env_id])
    parallel_api_test(module.parallel_env(shift="dropout", max_cycles=30), num_cycles=40)
    api_test(module.env(shift="attribute", max_cycles=30), num_cycles=20)


def test_options_without_a_shift_are_refused_by_the_module_too():
    module = importlib.import_module(MODULES["mcgd/Spread-v0"])
    with pytest.raises(ValueError, match="shift_options were given without a shift"):
        module.parallel_env(shift_options={"severity": 1})
