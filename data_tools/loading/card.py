"""The dataset card printed by ``mcgd data info``: what a file holds, in a dozen lines."""

from __future__ import annotations

import json
import os

import numpy as np

from data_tools.common.terminal_text import printable
from data_tools.file_format.schema import FORMAT_NAME
from data_tools.loading.dataset import OfflineDataset

CARD_CHUNK = 1 << 16
"""Transitions read at once when summarising attributes."""


def dataset_card(dataset: OfflineDataset) -> str:
    """A multi-line description of ``dataset`` (reads only the attribute arrays in full), its
    text from the file made :func:`~data_tools.common.terminal_text.printable`."""
    episodes = dataset.episodes
    lines = [
        (
            "File",
            f"{dataset.path} ({os.path.getsize(dataset.path) / 1e6:.1f} MB, "
            f"{FORMAT_NAME} format v{dataset.format_version})",
        ),
        ("Environment", f"{dataset.env_id} {json.dumps(dataset.env_kwargs, sort_keys=True)}"),
        (
            "Agents",
            f"{dataset.num_agents} ({', '.join(dataset.agents)}); per step: obs "
            f"{dataset.obs_dim}, action {dataset.act_dim}, state {dataset.state_dim}",
        ),
        ("Quality", dataset.quality),
        ("Behaviour", json.dumps(dataset.behavior_policy, sort_keys=True)),
        (
            "Size",
            f"{dataset.num_transitions:,} transitions in {dataset.num_episodes:,} episodes "
            f"(length {episodes.length.min()} to {episodes.length.max()}, "
            f"mean {episodes.length.mean():.1f})",
        ),
        ("Team return", _spread(dataset.episode_returns)),
        ("Normalised", _normalised(dataset)),
        ("Seeds", _seeds(dataset)),
        ("Attributes", _attributes(dataset)),
        ("Shift", _shift(dataset)),
        (
            "Created by",
            f"{dataset.metadata.created_by} (mcgd-suite {dataset.metadata.package_version})",
        ),
    ]
    width = max(len(label) for label, _ in lines) + 1
    return "\n".join(f"{label + ':':<{width}} {printable(text)}" for label, text in lines)


def _spread(values: np.ndarray) -> str:
    return (
        f"{values.mean():.1f} ± {values.std():.1f} (min {values.min():.1f}, max {values.max():.1f})"
    )


def _normalised(dataset: OfflineDataset) -> str:
    low, high = dataset.ref_random_return, dataset.ref_expert_return
    if not (np.isfinite(low) and np.isfinite(high)) or low == high:
        return f"unknown (reference returns: random {low}, expert {high})"
    scores = dataset.normalized_score(dataset.episode_returns)
    return f"{_spread(scores)} (references: random {low:g}, expert {high:g})"


def _seeds(dataset: OfflineDataset) -> str:
    seed = dataset.metadata.seed
    generation = "unknown" if seed < 0 else str(seed)
    resets = dataset.episodes.seed
    known = resets[resets >= 0]
    if known.size == 0:
        return f"generation {generation}; episode reset seeds unknown"
    return (
        f"generation {generation}; episode reset seeds {known.min()} to {known.max()} "
        f"({np.unique(known).size:,} distinct, {resets.size - known.size:,} unknown)"
    )


def _attributes(dataset: OfflineDataset) -> str:
    if not dataset.attribute_names:
        return "none recorded"
    low, high, total = {}, {}, {}
    for chunk in dataset.iter_chunks(CARD_CHUNK, ["attributes"]):
        for name, values in chunk["attributes"].items():
            low[name] = min(low.get(name, np.inf), float(values.min()))
            high[name] = max(high.get(name, -np.inf), float(values.max()))
            total[name] = total.get(name, 0.0) + float(values.sum(dtype=np.float64))
    parts = []
    for name, shape in dataset.layout.attribute_shapes.items():
        kind = ("world", "per agent", "per joint")[len(shape)]
        mean = total[name] / (dataset.num_transitions * max(1, int(np.prod(shape))))
        parts.append(f"{name} ({kind}): mean {mean:.3g}, range [{low[name]:.3g}, {high[name]:.3g}]")
    return "; ".join(parts)


def _shift(dataset: OfflineDataset) -> str:
    if not dataset.episodes.shift:
        return "none recorded"
    return "; ".join(
        f"{name} {values.dtype} {values.shape}: range [{values.min()}, {values.max()}]"
        for name, values in dataset.episodes.shift.items()
    )
