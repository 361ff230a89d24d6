"""The shipped behaviour policies: every level loads, generates, and the levels are ordered."""

import numpy as np
import pytest

import data_tools
import mcgd_envs
from data_tools.behavior.catalogue import POLICY_ROOT, shipped_levels, task_slug
from data_tools.behavior.levels import levels_of
from data_tools.generation.generate import generate, load_level

SHIPPED = [
    env_id
    for env_id in (
        "mcgd/Spread-v0",
        "mcgd/Tag-v0",
        "mcgd/World-v0",
        "mcgd/HalfCheetah-2x3-v0",
        "mcgd/Ant-2x4-v0",
        "mcgd/Ant-4x2-v0",
    )
    if (POLICY_ROOT / task_slug(env_id) / "levels.json").exists()
]
TOP_TO_BOTTOM = {"mpe": ("expert", "medium", "random"), "mamujoco": ("good", "medium", "poor")}
EPISODES = {"mpe": 200, "mamujoco": 3}


def test_spread_policies_are_shipped():
    assert "mcgd/Spread-v0" in SHIPPED


@pytest.mark.parametrize("env_id", SHIPPED)
def test_every_level_of_a_shipped_task_loads(env_id):
    for level in levels_of(env_id):
        behaviour = load_level(env_id, level)
        assert behaviour.name == level
    assert shipped_levels(env_id)["env_id"] == env_id


@pytest.mark.parametrize("env_id", SHIPPED)
def test_quality_levels_are_ordered_by_mean_return(env_id, tmp_path):
    family = mcgd_envs.spec(env_id).family
    means = []
    for level in TOP_TO_BOTTOM[family]:
        path = generate(
            env_id, level, EPISODES[family], 100, tmp_path / f"{level}.h5", progress=False
        )
        means.append(data_tools.load(path).episode_returns.mean())
    assert means[0] > means[1] > means[2], dict(zip(TOP_TO_BOTTOM[family], means))
    gains = np.diff(means[::-1])
    assert (gains > 0.1 * (means[0] - means[2])).all()  # each level is clearly apart
