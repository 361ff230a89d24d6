"""The bar chart of scores under shifts: one group of bars per shift, one bar per policy, each
the mean team return over seeds with the standard deviation as its error bar."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mcgd_envs.evaluation import METADATA, shift_results
from mcgd_envs.trajectory_plot import TITLES


def plot_shift_scores(
    results_by_policy: Mapping[str, Mapping[str, Any]], path: str | os.PathLike
) -> Path:
    """Draws the results of :func:`mcgd_envs.evaluation.evaluate_under_shifts`, one entry per
    policy (same shifts for all), into ``path`` (the suffix picks the format, e.g. ``.png``).

    Returns:
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = next(iter(results_by_policy.values()))
    shifts = list(shift_results(first))
    width = 0.8 / len(results_by_policy)
    centres = np.arange(len(shifts))
    figure, axis = plt.subplots(figsize=(2.0 + 1.6 * len(shifts), 3.8))
    for index, (name, results) in enumerate(results_by_policy.items()):
        means = [results[shift]["mean"] for shift in shifts]
        stds = [results[shift]["std"] for shift in shifts]
        offsets = centres + (index - (len(results_by_policy) - 1) / 2) * width
        bars = axis.bar(offsets, means, width * 0.9, yerr=stds, capsize=3, label=name)
        axis.bar_label(bars, fmt="%.1f", label_type="center", fontsize=7, color="white")
    axis.set_xticks(centres, [TITLES.get(shift, shift) for shift in shifts])
    axis.axhline(0.0, color="black", lw=0.6)
    axis.set_ylabel("team return (mean ± std over seeds)")
    metadata = first[METADATA]
    axis.set_title(
        f"{metadata['env_id']}, {metadata['episodes']} episodes x {len(metadata['seeds'])} seeds"
    )
    axis.legend(
        fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=len(results_by_policy)
    )
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
