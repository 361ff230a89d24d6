"""PyTorch views of a dataset: a map-style ``Dataset`` and a seeded ``DataLoader`` of batches.

Imported only by the torch methods of :class:`data_tools.loading.dataset.OfflineDataset`, so
loading a dataset never imports torch.

The loader fetches each batch with one gather (``dataset.gather(indices)``) rather than one call
per transition, so it runs at the speed of :meth:`OfflineDataset.sample`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch.utils.data import BatchSampler, DataLoader, Dataset, RandomSampler, SequentialSampler

from data_tools.loading.batches import GatheredDataset, map_batch


def batch_to_tensors(batch: dict[str, Any], device: Any = "cpu") -> dict[str, Any]:
    """The arrays of a batch (nested dicts kept) as tensors on ``device``."""
    return map_batch(batch, lambda values: torch.as_tensor(values, device=device))


class TransitionDataset(Dataset):
    """Transitions as a ``torch.utils.data.Dataset``.

    ``items[i]`` is one transition (tensors without the batch dim); ``items[[i, j, ...]]`` is a
    batch (tensors with leading dim ``K``), which is what :func:`make_dataloader` asks for.
    """

    def __init__(self, dataset: GatheredDataset) -> None:
        self.dataset = dataset

    def __len__(self) -> int:
        return self.dataset.num_transitions

    def __getitem__(self, index: Any) -> dict[str, Any]:
        if np.ndim(index) == 0:
            batch = self.dataset.gather(np.asarray([index]))
            return batch_to_tensors(map_batch(batch, lambda values: values[0]))
        return batch_to_tensors(self.dataset.gather(np.asarray(index)))


def make_dataloader(
    dataset: GatheredDataset, batch_size: int, shuffle: bool, seed: int, drop_last: bool
) -> DataLoader:
    """Batches of ``batch_size`` transitions; with ``shuffle`` each pass is a permutation drawn
    from a ``torch.Generator`` seeded with ``seed`` (two loaders with one seed agree)."""
    items = TransitionDataset(dataset)
    if shuffle:
        order = RandomSampler(items, generator=torch.Generator().manual_seed(int(seed)))
    else:
        order = SequentialSampler(items)
    return DataLoader(
        items, sampler=BatchSampler(order, int(batch_size), drop_last), batch_size=None
    )
