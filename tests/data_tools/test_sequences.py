"""Windows inside episodes: placement, stride, padding of short episodes."""

from __future__ import annotations

import numpy as np
import pytest

from data_tools import load

# Episodes of the `episodes` fixture: 6, 3, 1 and 10 steps starting at 0, 6, 9, 10.


def test_windows_stay_inside_their_episodes(dataset_path):
    windows = load(dataset_path).sequences(4)
    # 6 steps: starts 0..2; 3 steps and 1 step: one padded window each; 10 steps: starts 10..16.
    assert windows.starts.tolist() == [0, 1, 2, 6, 9, 10, 11, 12, 13, 14, 15, 16]
    assert windows.valid_lengths.tolist() == [4, 4, 4, 3, 1] + [4] * 7
    assert windows.episode.tolist() == [0, 0, 0, 1, 2] + [3] * 7


def test_stride_spaces_window_starts(dataset_path):
    windows = load(dataset_path).sequences(3, stride=3)
    assert windows.starts.tolist() == [0, 3, 6, 9, 10, 13, 16]


def test_window_rows_are_consecutive_transitions(dataset_path):
    dataset = load(dataset_path)
    batch = dataset.sequences(4)[[6]]  # transitions 11..14
    assert batch["observations"].shape == (1, 4, 3, 18)
    assert np.array_equal(batch["observations"][0], dataset.observations[11:15])
    assert np.array_equal(batch["next_observations"][0], dataset.next_observations[11:15])
    assert batch["mask"].tolist() == [[True] * 4]
    assert batch["start"].tolist() == [11]


def test_short_episodes_are_padded_with_zeros_and_masked(dataset_path):
    dataset = load(dataset_path)
    batch = dataset.sequences(4)[[3, 4]]  # the 3-step and the 1-step episode
    assert batch["mask"].tolist() == [[True, True, True, False], [True, False, False, False]]
    assert np.array_equal(batch["observations"][0, :3], dataset.observations[6:9])
    assert not batch["observations"][0, 3].any()
    assert not batch["truncations"][1, 1:].any() and batch["truncations"][1, 0]
    assert not batch["attributes"]["speed"][1, 1:].any()
    assert np.array_equal(batch["next_observations"][1, 0], dataset.episodes.final_observations[2])


def test_window_sampling_is_seeded(dataset_path):
    windows = load(dataset_path).sequences(5)
    first = windows.sample(8, np.random.default_rng(4))
    again = windows.sample(8, np.random.default_rng(4))
    assert first["observations"].shape == (8, 5, 3, 18)
    assert np.array_equal(first["start"], again["start"])
    assert np.array_equal(first["actions"], again["actions"])


def test_bad_window_sizes_are_rejected(dataset_path):
    with pytest.raises(ValueError, match="at least 1"):
        load(dataset_path).sequences(0)
