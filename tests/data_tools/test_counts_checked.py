"""Counts a dataset is asked for are integers, never coerced, and bounded by what can run: a
batch that cannot fit in memory and windows longer than every episode are refused at once."""

from __future__ import annotations

import numpy as np
import pytest

import data_tools


@pytest.mark.parametrize("size", [2.5, "8", True, 0, -3, None])
def test_sample_takes_a_positive_integer_only(size, dataset_path):
    dataset = data_tools.load(dataset_path)
    with pytest.raises(ValueError, match="batch_size must be"):
        dataset.sample(size, np.random.default_rng(0))


def test_sample_takes_numpy_integers(dataset_path):
    dataset = data_tools.load(dataset_path)
    assert dataset.sample(np.int64(4), np.random.default_rng(0))["observations"].shape[0] == 4


def test_a_batch_that_cannot_fit_in_memory_is_refused_before_anything_is_drawn(dataset_path):
    dataset = data_tools.load(dataset_path)
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    with pytest.raises(ValueError, match=r"transitions of '.*' need about .* Ask for at most"):
        dataset.sample(10**15, rng)
    assert rng.bit_generator.state == state


@pytest.mark.parametrize(("length", "stride"), [(2.5, 1), (2, 1.5), ("3", 1), (0, 1), (2, 0)])
def test_sequences_take_positive_integers_only(length, stride, dataset_path):
    dataset = data_tools.load(dataset_path)
    with pytest.raises(ValueError, match="(length|stride) must be"):
        dataset.sequences(length, stride)


def test_windows_longer_than_every_episode_are_refused(dataset_path):
    dataset = data_tools.load(dataset_path)
    longest = int(dataset.episodes.length.max())
    assert len(dataset.sequences(longest)) >= 1
    with pytest.raises(ValueError, match=f"longer than the longest episode .* at most {longest}"):
        dataset.sequences(10**9)
