"""Importing OMAR's per-agent .npy layout, built here as a small synthetic folder."""

from __future__ import annotations

import numpy as np
import pytest

from data_tools import (
    CorruptDatasetError,
    MissingKeyError,
    SchemaError,
    import_omar,
    load,
    validate,
)

EPISODES, LENGTH, AGENTS, OBS_DIM, ACT_DIM = 6, 25, 3, 18, 2  # the sizes of mcgd/Spread-v0


@pytest.fixture
def omar_folder(tmp_path):
    """An OMAR-style folder: per agent float64 obs/acs/next_obs (T, dim), rews and dones (T, 1),
    6 contiguous episodes of 25 steps, no dones; returns (folder, per-episode observations)."""
    rng = np.random.default_rng(0)
    folder = tmp_path / "simple_spread" / "expert"
    folder.mkdir(parents=True)
    trajectory = rng.normal(size=(EPISODES, LENGTH + 1, AGENTS, OBS_DIM))
    rows = EPISODES * LENGTH
    for i in range(AGENTS):
        np.save(folder / f"obs_{i}.npy", trajectory[:, :-1, i].reshape(rows, OBS_DIM))
        np.save(folder / f"next_obs_{i}.npy", trajectory[:, 1:, i].reshape(rows, OBS_DIM))
        np.save(folder / f"acs_{i}.npy", rng.uniform(-1, 1, size=(rows, ACT_DIM)))
        np.save(folder / f"rews_{i}.npy", np.full((rows, 1), float(i + 1)))
        np.save(folder / f"dones_{i}.npy", np.zeros((rows, 1)))
    return folder, trajectory


def import_to(tmp_path, folder, **options):
    return import_omar(
        folder, tmp_path / "spread.h5", env_id="mcgd/Spread-v0", quality="expert", **options
    )


def test_import_keeps_every_value_and_infers_episodes(tmp_path, omar_folder):
    folder, trajectory = omar_folder
    dataset = load(import_to(tmp_path, folder, ref_returns=(100.0, 500.0)))
    assert (dataset.num_transitions, dataset.num_episodes) == (150, 6)
    assert dataset.episodes.length.tolist() == [25] * 6
    observations = trajectory[:, :-1].reshape(150, AGENTS, OBS_DIM).astype(np.float32)
    assert np.array_equal(dataset.observations, observations)
    expected_next = trajectory[:, 1:].reshape(150, AGENTS, OBS_DIM).astype(np.float32)
    assert np.array_equal(dataset.next_observations, expected_next)
    assert np.array_equal(dataset.states, observations.reshape(150, AGENTS * OBS_DIM))
    assert np.array_equal(
        dataset.episodes.final_states, trajectory[:, -1].reshape(6, -1).astype(np.float32)
    )
    assert np.array_equal(np.load(folder / "acs_2.npy").astype(np.float32), dataset.actions[:, 2])


def test_import_records_what_is_unknown(tmp_path, omar_folder):
    dataset = load(import_to(tmp_path, omar_folder[0], ref_returns=(100.0, 500.0)))
    assert dataset.truncations.sum() == 6 and not dataset.terminations.any()
    assert dataset.episodes.seed.tolist() == [-1] * 6 and dataset.metadata.seed == -1
    assert dataset.agents == ("agent_0", "agent_1", "agent_2")
    assert dataset.behavior_policy == {"source": "OMAR", "folder": "expert"}
    assert dataset.rewards[0].tolist() == [1.0, 2.0, 3.0]
    assert dataset.episode_returns.tolist() == [50.0] * 6  # mean over agents 2.0, 25 steps
    assert dataset.normalized_score(300.0) == 50.0
    assert dataset.attribute_names == ()
    assert validate(tmp_path / "spread.h5").num_transitions == 150


def test_done_at_an_episode_end_becomes_a_termination(tmp_path, omar_folder):
    folder = omar_folder[0]
    dones = np.zeros((150, 1))
    dones[49] = 1.0
    np.save(folder / "dones_1.npy", dones)
    dataset = load(import_to(tmp_path, folder))
    assert np.flatnonzero(dataset.terminations).tolist() == [49]
    assert dataset.truncations.sum() == 5


def test_wrong_episode_length_contradicts_next_obs(tmp_path, omar_folder):
    with pytest.raises(SchemaError, match=r"next_obs\[24\] != obs\[25\].*episode length"):
        import_to(tmp_path, omar_folder[0], episode_length=15)
    assert [path.name for path in tmp_path.iterdir()] == ["simple_spread"]  # no output, no temp


def test_length_that_does_not_divide_the_data_is_rejected(tmp_path, omar_folder):
    with pytest.raises(
        SchemaError, match="150 transitions, not a multiple of the episode length 40"
    ):
        import_to(tmp_path, omar_folder[0], episode_length=40)


def test_done_inside_an_episode_is_rejected(tmp_path, omar_folder):
    folder = omar_folder[0]
    dones = np.zeros(150)
    dones[30] = 1.0
    np.save(folder / "dones_0.npy", dones)
    with pytest.raises(SchemaError, match="marks transition 30 as done inside an episode"):
        import_to(tmp_path, folder)


def test_missing_file_is_named(tmp_path, omar_folder):
    (omar_folder[0] / "next_obs_1.npy").unlink()
    with pytest.raises(MissingKeyError, match="has no next_obs_1.npy"):
        import_to(tmp_path, omar_folder[0])


def test_agents_with_different_lengths_are_rejected(tmp_path, omar_folder):
    np.save(omar_folder[0] / "acs_1.npy", np.zeros((149, ACT_DIM)))
    with pytest.raises(SchemaError, match=r"acs_1.npy' has shape \(149, 2\), expected \(150, 2\)"):
        import_to(tmp_path, omar_folder[0])


def test_unregistered_env_id_is_rejected(tmp_path, omar_folder):
    with pytest.raises(ValueError, match="Unknown environment id 'mcgd/Sprad-v0'"):
        import_omar(omar_folder[0], tmp_path / "x.h5", env_id="mcgd/Sprad-v0", quality="expert")


def test_unreadable_array_file_is_corrupt(tmp_path, omar_folder):
    (omar_folder[0] / "rews_2.npy").write_bytes(b"not an array")
    with pytest.raises(CorruptDatasetError, match=r"rews_2.npy' is not a readable .npy array"):
        import_to(tmp_path, omar_folder[0])
