"""Every shifted id passes the PettingZoo and Gymnasium API checks."""

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test

import mcgd_envs

SHIFTED_IDS = [i for i in mcgd_envs.registered_ids() if "Shift-v" in i or "Dropout-v" in i]


def test_every_task_has_both_shifted_ids():
    assert len(SHIFTED_IDS) == 12


@pytest.mark.parametrize("env_id", SHIFTED_IDS)
def test_shifted_parallel_api(env_id):
    parallel_api_test(mcgd_envs.make_parallel(env_id), num_cycles=60)


@pytest.mark.parametrize("env_id", SHIFTED_IDS)
def test_shifted_aec_api(env_id):
    api_test(mcgd_envs.make_aec(env_id), num_cycles=30)


@pytest.mark.parametrize("env_id", SHIFTED_IDS)
def test_shifted_gymnasium_env_passes_check_env(env_id):
    check_env(gymnasium.make(env_id).unwrapped, skip_render_check=True)
