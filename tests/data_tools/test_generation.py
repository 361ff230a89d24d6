"""Generated datasets: every episode replays in its env, the same seed gives the same file,
shifts are recorded, and an interrupted run leaves nothing behind."""

import numpy as np
import pytest

import data_tools
from data_tools.generation import generate as generation
from data_tools.generation.generate import generate
from data_tools.loading.replay import replay_all, replay_difference


@pytest.fixture(scope="module")
def spread_random(tmp_path_factory):
    return generate(
        "mcgd/Spread-v0",
        "random",
        60,
        11,
        tmp_path_factory.mktemp("gen") / "spread.h5",
        num_envs=25,
        progress=False,
    )


def test_every_spread_episode_replays_exactly(spread_random):
    dataset = data_tools.load(spread_random)
    assert dataset.num_episodes == 60 and dataset.num_transitions == 60 * 25
    assert replay_all(dataset) == 0.0


def test_episode_seeds_follow_the_generation_seed(spread_random):
    np.testing.assert_array_equal(data_tools.load(spread_random).episodes.seed, 11 + np.arange(60))


def test_same_seed_gives_identical_arrays(spread_random, tmp_path):
    again = data_tools.load(
        generate(
            "mcgd/Spread-v0", "random", 60, 11, tmp_path / "again.h5", num_envs=25, progress=False
        )
    )
    first = data_tools.load(spread_random)
    for name in ("observations", "actions", "rewards", "team_rewards", "truncations"):
        assert np.array_equal(getattr(first, name), getattr(again, name)), name
    assert np.array_equal(first.attributes["speed"], again.attributes["speed"])


def test_dropout_data_records_the_shift_and_replays(tmp_path):
    path = generate(
        "mcgd/Tag-v0", "random", 12, 3, tmp_path / "tag.h5", shift="dropout", progress=False
    )
    dataset = data_tools.load(path)
    assert dataset.env_kwargs == {"shift": "dropout"}
    speed = dataset.attributes["speed"]
    assert ((speed == 0).sum(axis=1) == 1).all()  # exactly one dropped agent at every step
    dropped = dataset.episodes.shift["dropout_agent_index"]
    starts = dataset.episodes.start
    np.testing.assert_array_equal(np.argmin(speed[starts], axis=1), dropped)
    assert replay_all(dataset) == 0.0


def test_mujoco_episodes_replay_exactly(tmp_path):
    path = generate(
        "mcgd/HalfCheetah-2x3-v0", "random", 2, 5, tmp_path / "cheetah.h5", progress=False
    )
    dataset = data_tools.load(path)
    assert dataset.num_transitions == 2000
    assert max(replay_difference(dataset, 1).values()) == 0.0


def test_joint_dropout_data_records_the_joint_and_replays(tmp_path):
    path = generate(
        "mcgd/HalfCheetah-2x3-v0",
        "random",
        3,
        8,
        tmp_path / "c.h5",
        shift="dropout",
        progress=False,
    )
    dataset = data_tools.load(path)
    assert dataset.format_version == 2
    joint_power = dataset.attributes["joint_power"]  # (T, N, act_dim)
    assert joint_power.shape == (3000, 2, 3)
    starts = dataset.episodes.start
    dropped = np.argwhere(joint_power[starts] == 0.0)  # (episode, agent, joint) per episode
    shift = dataset.episodes.shift
    np.testing.assert_array_equal(dropped[:, 0], np.arange(3))
    np.testing.assert_array_equal(dropped[:, 1], shift["dropout_agent_index"])
    np.testing.assert_array_equal(dropped[:, 2], shift["dropout_joint_index"])
    assert max(replay_difference(dataset, 1).values()) == 0.0


def test_interrupted_generation_leaves_no_file(tmp_path, monkeypatch):
    waves = []
    original = generation.collect_wave

    def interrupt_second_wave(*args, **kwargs):
        if waves:
            raise KeyboardInterrupt
        waves.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(generation, "collect_wave", interrupt_second_wave)
    with pytest.raises(KeyboardInterrupt):
        generate(
            "mcgd/Spread-v0", "random", 50, 0, tmp_path / "cut.h5", num_envs=10, progress=False
        )
    assert list(tmp_path.iterdir()) == []


def test_unknown_quality_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="unknown quality 'legendary'"):
        generate("mcgd/Spread-v0", "legendary", 5, 0, tmp_path / "x.h5", progress=False)


def test_data_at_a_dropout_severity_records_it_and_replays(tmp_path):
    options = {"severity": 1.5}
    path = generate(
        "mcgd/Spread-v0", "random", 6, 2, tmp_path / "s.h5", "dropout", options, progress=False
    )
    dataset = data_tools.load(path)
    assert dataset.env_kwargs == {"shift": "dropout", "shift_options": options}
    shift = dataset.episodes.shift
    assert shift["dropout_agents"].shape == (6, 2)
    assert np.all(shift["dropout_agents"][:, 0] != shift["dropout_agents"][:, 1])
    assert np.all(shift["late_dropout_step"] == 12)
    speed, starts = dataset.attributes["speed"], dataset.episodes.start
    assert np.all((speed[starts] == 0).sum(axis=1) == 1)  # one agent from the start
    assert np.all((speed[starts + 12] == 0).sum(axis=1) == 2)  # the second from step 12
    assert replay_all(dataset) == 0.0
    command = generation.generate_command(
        "mcgd/Spread-v0", "random", 6, 2, path, "dropout", options
    )
    assert command.endswith("""--shift dropout --shift-options '{"severity": 1.5}' -o s.h5""")


def test_data_at_severity_0_is_the_standard_worlds(tmp_path):
    standard = generate("mcgd/Spread-v0", "random", 4, 1, tmp_path / "a.h5", progress=False)
    graded = generate(
        "mcgd/Spread-v0",
        "random",
        4,
        1,
        tmp_path / "b.h5",
        "attribute",
        {"severity": 0},
        progress=False,
    )
    first, second = data_tools.load(standard), data_tools.load(graded)
    for name in ("observations", "actions", "rewards"):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name


def test_shift_options_need_a_shift(tmp_path):
    with pytest.raises(ValueError, match="give --shift too"):
        generate("mcgd/Spread-v0", "random", 1, 0, tmp_path / "x.h5", None, {"severity": 1})
