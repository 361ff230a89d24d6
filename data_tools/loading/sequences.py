"""Fixed-length windows of consecutive transitions that never cross an episode boundary.

An episode of ``L >= length`` steps gives the windows starting at its steps
``0, stride, 2 * stride, ...`` that fit inside it. An episode shorter than ``length`` gives one
window at its start, padded: its steps from ``L`` on hold zeros (``False`` for flags) and have
``mask`` ``False``. No episode is skipped.

>>> windows = dataset.sequences(8)  # doctest: +SKIP
>>> batch = windows.sample(32, np.random.default_rng(0))  # doctest: +SKIP
>>> batch["observations"].shape, batch["mask"].shape  # doctest: +SKIP
((32, 8, 3, 18), (32, 8))
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from data_tools.loading.batches import GatheredDataset, map_batch
from mcgd_envs.sizes import checked_count


class SequenceView:
    """The windows of one dataset, gathered on demand.

    Attributes:
        length: steps per window.
        stride: steps between the starts of consecutive windows of one episode.
        starts: int64 ``(W,)``, index of each window's first transition.
        valid_lengths: int64 ``(W,)``, real (unpadded) steps of each window.
        episode: int64 ``(W,)``, the episode each window lies in.
    """

    def __init__(self, dataset: GatheredDataset, length: int, stride: int = 1) -> None:
        length, stride = checked_count(length, "length"), checked_count(stride, "stride")
        episode_lengths = dataset.episodes.length
        longest = int(episode_lengths.max())
        if length > longest:
            raise ValueError(
                f"length {length} is longer than the longest episode of '{dataset.path}' "
                f"({longest} steps): every window would be padding; ask for at most {longest}."
            )
        self.dataset, self.length, self.stride = dataset, length, stride
        counts = np.where(
            episode_lengths >= self.length, (episode_lengths - self.length) // self.stride + 1, 1
        )
        self.episode = np.repeat(np.arange(len(counts)), counts)
        first_window = np.repeat(np.cumsum(counts) - counts, counts)
        offsets = (np.arange(len(self.episode)) - first_window) * self.stride
        self.starts = dataset.episodes.start[self.episode] + offsets
        self.valid_lengths = np.minimum(self.length, episode_lengths[self.episode])

    def __len__(self) -> int:
        return len(self.starts)

    def __getitem__(self, windows: Any) -> dict[str, Any]:
        return self.gather(np.arange(len(self))[windows])

    def gather(self, windows: np.ndarray, keys: Sequence[str] | None = None) -> dict[str, Any]:
        """Windows ``windows`` (int ``(W,)``) as a batch with leading dims ``(W, length)``,
        plus ``mask`` bool ``(W, length)`` (``False`` on padding) and ``start`` ``(W,)``."""
        windows = np.atleast_1d(np.asarray(windows, dtype=np.int64))
        steps = np.arange(self.length)
        valid = self.valid_lengths[windows][:, None]
        mask = steps[None, :] < valid
        rows = self.starts[windows][:, None] + np.minimum(steps[None, :], valid - 1)
        flat = self.dataset.gather(rows.reshape(-1), keys)
        batch = map_batch(flat, lambda values: _pad(values, mask))
        batch["mask"] = mask
        batch["start"] = self.starts[windows]
        return batch

    def sample(
        self, batch_size: int, rng: np.random.Generator, keys: Sequence[str] | None = None
    ) -> dict[str, Any]:
        """``batch_size`` windows drawn uniformly with replacement."""
        return self.gather(rng.integers(0, len(self), size=int(batch_size)), keys)


def _pad(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    windowed = values.reshape(*mask.shape, *values.shape[1:])
    windowed[~mask] = 0
    return windowed
