"""AttributeShift: draws lie in Table 5's ranges, come from the env's seed, and change the world."""

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.wrappers import TABLE5_RANGES, AttributeShift


def test_mpe_shift_lowers_one_agent_and_keeps_the_others_standard():
    env = AttributeShift(mcgd_envs.make_parallel("mcgd/Spread-v0"))
    lowered = []
    for seed in range(200):
        _, infos = env.reset(seed=seed)
        speed = infos["agent_0"]["attributes"]["speed"]
        (name,) = infos["agent_0"]["shift"]["speed_agents"]
        index = env.possible_agents.index(name)
        others = np.delete(speed, index)
        assert 0.3 <= speed[index] <= 1.0
        assert ((0.8 <= others) & (others <= 1.0)).all()
        lowered.append(speed[index])
    assert min(lowered) < 0.4 and max(lowered) > 0.9  # the whole range [0.3, 1.0] is used


def test_same_seed_gives_the_same_shift():
    def draw(seed):
        env = mcgd_envs.make_parallel("mcgd/Tag-AttributeShift-v0", info_format="nested")
        return env.reset(seed=seed)[1]["predator_0"]["attributes"]["speed"]

    np.testing.assert_array_equal(draw(7), draw(7))
    assert not np.array_equal(draw(7), draw(8))


def test_fixed_values_can_be_kept_across_episodes():
    env = AttributeShift(
        mcgd_envs.make_parallel("mcgd/Spread-v0"),
        ranges={"speed": (0.3, 1.0)},
        agents="all",
        resample=False,
    )
    first = env.reset(seed=0)[1]["agent_0"]["attributes"]["speed"]
    second = env.reset(seed=1)[1]["agent_0"]["attributes"]["speed"]
    np.testing.assert_array_equal(first, second)


def test_slower_agent_travels_less_under_the_same_actions():
    def distance(speed_range):
        env = AttributeShift(
            mcgd_envs.make_parallel("mcgd/Spread-v0", speed_range=(1.0, 1.0)),
            ranges={"speed": speed_range},
            agents=["agent_2"],
        )
        observations, _ = env.reset(seed=4)
        start = observations["agent_2"][2:4].copy()
        for _ in range(10):
            observations, *_ = env.step({a: np.array([1.0, 0.0]) for a in env.agents})
        return np.linalg.norm(observations["agent_2"][2:4] - start)

    assert distance((0.3, 0.3)) < 0.5 * distance((1.0, 1.0))


def test_unknown_attribute_is_a_clear_error_when_the_wrapper_is_made():
    with pytest.raises(ValueError, match=r"no attribute\(s\) \['power'\]; it has \['speed'\]"):
        AttributeShift(mcgd_envs.make_parallel("mcgd/Spread-v0"), ranges={"power": (0.8, 1.2)})


def test_table5_ranges_are_the_papers_as_multipliers():
    assert TABLE5_RANGES["speed"] == (0.3, 1.0)
    assert TABLE5_RANGES["power"] == (0.8, 1.2)
    np.testing.assert_allclose(TABLE5_RANGES["density"], (0.75, 1.25))
    np.testing.assert_allclose(np.array(TABLE5_RANGES["friction"]) * 0.4, (0.25, 0.55))


@pytest.mark.parametrize(
    "env_id", ["mcgd/Spread-AttributeShift-v0", "mcgd/HalfCheetah-2x3-AttributeShift-v0"]
)
def test_kept_values_are_kept_per_world_of_a_vector_env(env_id):
    options = {"resample": False}
    batch = mcgd_envs.vector_env(env_id, 3, seed=5, shift_options=options)
    attributes = [batch.reset(seed=5)[1]["attributes"]]
    attributes.append(batch.reset()[1]["attributes"])  # every world's second episode
    for b in range(3):
        single = mcgd_envs.make_parallel(env_id, info_format="nested", shift_options=options)
        agent = single.possible_agents[0]
        for episode, seed in enumerate((5 + b, None)):
            expected = single.reset(seed=seed)[1][agent]["attributes"]
            for name, values in expected.items():
                np.testing.assert_array_equal(attributes[episode][name][b], values)
    for name in attributes[0]:
        np.testing.assert_array_equal(attributes[0][name], attributes[1][name])
