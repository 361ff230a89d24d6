"""What the views of a dataset (windows, PyTorch datasets) need of it, and how they map a
batch: the level below :mod:`data_tools.loading.dataset`, which builds those views."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from data_tools.file_format.episodes import EpisodeTable


class GatheredDataset(Protocol):
    """A dataset that gathers transitions by index
    (:class:`data_tools.loading.dataset.OfflineDataset` is one).

    Attributes:
        path: the file.
        num_transitions: ``T``.
        episodes: the episode table (``start``, ``length`` ... per episode).
    """

    path: Path
    num_transitions: int
    episodes: EpisodeTable

    def gather(self, indices: np.ndarray, keys: Sequence[str] | None = None) -> dict[str, Any]:
        """Transitions ``indices (K,)`` as a batch of arrays with leading dim ``K``."""


def map_batch(batch: Mapping[str, Any], function: Callable[[np.ndarray], Any]) -> dict[str, Any]:
    """``batch`` with ``function`` applied to every array, nested dicts (``attributes``) kept."""
    return {
        key: map_batch(value, function) if isinstance(value, Mapping) else function(value)
        for key, value in batch.items()
    }
