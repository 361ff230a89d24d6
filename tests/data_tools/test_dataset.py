"""The loader: derived next observations, batches in memory and on disk, scores, chunks."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from data_tools import DatasetError, load, write_dataset
from data_tools.file_format import schema
from data_tools.loading.dataset import BATCH_KEYS

# Episodes of the `episodes` fixture: 6, 3, 1 and 10 steps starting at 0, 6, 9, 10.
EPISODE_ENDS = (5, 8, 9, 19)


def test_next_observations_follow_within_episodes_and_end_with_final(dataset_path, episodes):
    dataset = load(dataset_path)
    observations, finals = episodes["observations"], episodes["final_observations"]
    following = dataset.next_observations
    inside = np.setdiff1d(np.arange(20), EPISODE_ENDS)
    assert np.array_equal(following[inside], observations[inside + 1])
    for episode, end in enumerate(EPISODE_ENDS):
        assert np.array_equal(following[end], finals[episode])
    assert np.array_equal(following[9], finals[2])  # the one-step episode


def test_next_states_derive_like_next_observations(dataset_path, episodes):
    dataset = load(dataset_path)
    assert np.array_equal(dataset.next_states[:5], episodes["states"][1:6])
    assert np.array_equal(dataset.next_states[5], episodes["final_states"][0])
    assert np.array_equal(dataset.next_states[19], episodes["final_states"][3])


def test_sample_has_every_key_with_leading_batch_dim(dataset_path):
    batch = load(dataset_path).sample(64, np.random.default_rng(0))
    assert tuple(batch) == BATCH_KEYS
    assert batch["observations"].shape == (64, 3, 18)
    assert batch["next_observations"].shape == (64, 3, 18)
    assert batch["actions"].shape == (64, 3, 2)
    assert batch["rewards"].shape == (64, 3)
    assert batch["team_rewards"].shape == batch["terminations"].shape == (64,)
    assert batch["states"].shape == batch["next_states"].shape == (64, 54)
    assert batch["attributes"]["speed"].shape == (64, 3)
    assert batch["attributes"]["friction"].shape == (64,)


def test_sample_rows_are_the_drawn_transitions(dataset_path):
    dataset = load(dataset_path)
    indices = np.random.default_rng(5).integers(0, 20, size=32)
    batch = dataset.sample(32, np.random.default_rng(5))
    assert np.array_equal(batch["observations"], dataset.observations[indices])
    assert np.array_equal(batch["next_observations"], dataset.next_observations[indices])
    assert np.array_equal(batch["attributes"]["speed"], dataset.attributes["speed"][indices])


def test_same_seed_same_batch_and_other_seed_other_batch(dataset_path):
    dataset = load(dataset_path)
    first = dataset.sample(16, np.random.default_rng(1))
    again = dataset.sample(16, np.random.default_rng(1))
    other = dataset.sample(16, np.random.default_rng(2))
    assert np.array_equal(first["actions"], again["actions"])
    assert not np.array_equal(first["actions"], other["actions"])


def test_on_disk_batches_equal_in_memory_batches(dataset_path):
    in_memory = load(dataset_path)
    with load(dataset_path, in_memory=False) as on_disk:
        assert not on_disk.in_memory
        disk = on_disk.sample(50, np.random.default_rng(3))
        memory = in_memory.sample(50, np.random.default_rng(3))
        for key in BATCH_KEYS[:-1]:
            assert np.array_equal(disk[key], memory[key]), key
        assert np.array_equal(disk["attributes"]["speed"], memory["attributes"]["speed"])


def test_on_disk_gather_reads_across_many_chunks(
    tmp_path, make_episodes, writer_options, monkeypatch
):
    monkeypatch.setattr(schema, "CHUNK_BYTES", 4096)  # 64 transitions per observation chunk
    path = write_dataset(tmp_path / "big.h5", make_episodes([25] * 40), **writer_options())
    memory = load(path)
    with load(path, in_memory=False) as disk:
        indices = np.array([999, 0, 24, 25, 64, 63, 24, 700, 3, 128, 127])
        for key in ("observations", "next_observations", "states", "next_states"):
            assert np.array_equal(disk.gather(indices, [key])[key], memory.gather(indices)[key])


def test_on_disk_dataset_has_no_whole_arrays(dataset_path):
    with load(dataset_path, in_memory=False) as dataset:
        with pytest.raises(DatasetError, match="in_memory=False"):
            dataset.observations  # noqa: B018


def test_iter_chunks_covers_all_transitions_in_order(dataset_path):
    memory = load(dataset_path)
    with load(dataset_path, in_memory=False) as disk:
        chunks = list(disk.iter_chunks(7))
    assert [len(chunk["actions"]) for chunk in chunks] == [7, 7, 6]
    for key in ("observations", "next_observations", "next_states", "terminations"):
        joined = np.concatenate([chunk[key] for chunk in chunks])
        assert np.array_equal(joined, getattr(memory, key)), key
    speed = np.concatenate([chunk["attributes"]["speed"] for chunk in chunks])
    assert np.array_equal(speed, memory.attributes["speed"])


def test_iter_chunks_with_keys_reads_only_those(dataset_path):
    chunk = next(load(dataset_path).iter_chunks(20, ["rewards", "next_states"]))
    assert list(chunk) == ["rewards", "next_states"]


def test_unknown_keys_are_named(dataset_path):
    with pytest.raises(ValueError, match=r"unknown batch keys \['obs'\]"):
        load(dataset_path).sample(2, np.random.default_rng(0), keys=["obs"])


def test_gather_rejects_out_of_range_indices(dataset_path):
    with pytest.raises(IndexError, match=r"\[0, 20\)"):
        load(dataset_path).gather(np.array([20]))


def test_normalized_score_uses_the_reference_returns(dataset_path):
    dataset = load(dataset_path)  # references: random -10, expert 30
    assert dataset.normalized_score(-10.0) == 0.0
    assert dataset.normalized_score(30.0) == 100.0
    assert np.allclose(dataset.normalized_score([10.0, 50.0, -20.0]), [50.0, 150.0, -25.0])


def test_normalized_score_without_references_is_an_error(tmp_path, episodes, writer_options):
    options = writer_options(ref_returns=(float("nan"), 30.0))
    dataset = load(write_dataset(tmp_path / "x.h5", episodes, **options))
    with pytest.raises(DatasetError, match="has no reference returns"):
        dataset.normalized_score(1.0)


def test_episode_returns_are_team_return_sums(dataset_path):
    dataset = load(dataset_path)
    sums = [dataset.team_rewards[a:b].astype(np.float64).sum() for a, b in [(0, 6), (6, 9)]]
    assert np.allclose(dataset.episode_returns[:2], sums, rtol=1e-12)
    assert dataset.episode_returns.shape == (4,)


def test_metadata_properties(dataset_path):
    dataset = load(dataset_path)
    sizes = (dataset.num_agents, dataset.obs_dim, dataset.act_dim, dataset.state_dim)
    assert sizes == (3, 18, 2, 54)
    assert dataset.attribute_names == ("friction", "speed")
    assert dataset.format_version == 2
    assert len(dataset) == 20


def test_loading_and_sampling_do_not_import_torch(dataset_path):
    script = (
        "import sys, numpy, data_tools\n"
        f"data_tools.load({str(dataset_path)!r}).sample(4, numpy.random.default_rng(0))\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
