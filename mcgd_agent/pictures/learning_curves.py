"""Learning curves from the ``progress.jsonl`` of training runs: the standard-world evaluations a
run logs every ``--eval-every`` steps, or any loss or diagnostic its train lines log
(``metric``), one line per method.

Runs whose folders differ only in a ``-seed<k>`` suffix (``mcgd-seed0``, ``mcgd-seed1``, as
``mcgd reproduce`` names them) are one method: its line is the mean over the seeds at every step
they share, with a band of one standard deviation, and each seed's curve thin beside it.

>>> curves = read_curves(["runs/mcgd-seed0", "runs/mcgd-seed1", "runs/bc-seed0"])  # doctest: +SKIP
>>> sorted(curves)  # doctest: +SKIP
['bc', 'mcgd']
>>> plot_curves(curves, "curves.png", title="Spread expert")  # doctest: +SKIP
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mcgd_agent.training.trainer import PROGRESS_NAME, read_progress

_SEED_SUFFIX = re.compile(r"-seed\d+$")


RETURN = "return"
"""The metric of the standard-world evaluations; any other metric is a logged loss or
diagnostic (``q_gap``, ``critic_grad_norm``, ...) of the ``train`` lines."""


@dataclass(frozen=True)
class Curve:
    """One run's evaluations, or one logged value over its log lines.

    Attributes:
        run: the run directory.
        steps: int ``(E,)``, the training steps of the evaluations, increasing.
        returns: float ``(E,)``, their mean team returns (or the metric's values).
    """

    run: Path
    steps: np.ndarray
    returns: np.ndarray


def method_name(run: str | os.PathLike) -> str:
    """The method a run directory belongs to: its folder name without a ``-seed<k>`` suffix."""
    return _SEED_SUFFIX.sub("", Path(run).resolve().name)


def read_curve(run: str | os.PathLike, metric: str = RETURN) -> Curve:
    """The evaluations logged in ``run/progress.jsonl``, or the ``train`` lines' ``metric``.

    Raises:
        ValueError: no such log, or a log without evaluations or without ``metric`` (one line
            naming the run and the fix).
    """
    path = Path(run) / PROGRESS_NAME
    if not path.is_file():
        raise ValueError(
            f"'{run}' has no {PROGRESS_NAME}; pass run directories of 'mcgd train' or "
            "'mcgd reproduce'."
        )
    records = read_progress(path)
    if metric == RETURN:
        points = [(r["step"], r["return_mean"]) for r in records if r.get("kind") == "eval"]
        if not points:
            raise ValueError(
                f"'{run}' logged no evaluations; train it with '--eval-every N' (or a suite "
                "task's 'eval_every') to draw its learning curve."
            )
    else:
        train = [record for record in records if record.get("kind") == "train"]
        points = [(record["step"], record[metric]) for record in train if metric in record]
        if not points:
            logged = sorted({name for record in train for name in record} - {"step", "kind"})
            raise ValueError(
                f"'{run}' logged no {metric!r}; its train lines hold {', '.join(logged) or 'none'}."
            )
    steps = np.array([step for step, _ in points], dtype=np.int64)
    values = np.array([value for _, value in points], dtype=np.float64)
    return Curve(Path(run), steps, values)


def read_curves(runs: Sequence[str | os.PathLike], metric: str = RETURN) -> dict[str, list[Curve]]:
    """``{method: [its runs' curves of metric]}`` in the order the methods first appear in
    ``runs``."""
    curves: dict[str, list[Curve]] = {}
    for run in runs:
        curves.setdefault(method_name(run), []).append(read_curve(run, metric))
    return curves


def mean_curve(curves: Sequence[Curve]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The steps every curve evaluated at, and the mean and std of the returns there.

    Returns:
        ``steps`` int ``(E,)``, ``mean`` and ``std`` float ``(E,)`` (std 0 for one curve).
    """
    shared = set(curves[0].steps.tolist())
    for curve in curves[1:]:
        shared &= set(curve.steps.tolist())
    steps = np.array(sorted(shared), dtype=np.int64)
    table = np.stack(
        [curve.returns[np.searchsorted(curve.steps, steps)] for curve in curves]
    )  # (seeds, E)
    return steps, table.mean(axis=0), table.std(axis=0)


def plot_curves(
    curves: Mapping[str, Sequence[Curve]],
    path: str | os.PathLike,
    title: str = "",
    metric: str = RETURN,
) -> None:
    """Draws ``curves`` (from :func:`read_curves`) of ``metric`` into the picture ``path``
    (.png)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    for index, (method, runs) in enumerate(curves.items()):
        color = f"C{index % 10}"
        for curve in runs:
            axes.plot(curve.steps, curve.returns, color=color, linewidth=0.6, alpha=0.35)
        steps, mean, std = mean_curve(runs)
        seeds = f"{len(runs)} seed{'s' if len(runs) > 1 else ''}"
        axes.plot(steps, mean, color=color, linewidth=2.0, label=f"{method} ({seeds})")
        axes.fill_between(steps, mean - std, mean + std, color=color, alpha=0.15, linewidth=0)
    axes.set_xlabel("training step")
    axes.set_ylabel("mean team return (standard world)" if metric == RETURN else metric)
    axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend(fontsize="small")
    figure.tight_layout()
    figure.savefig(path, format="png")
    plt.close(figure)
