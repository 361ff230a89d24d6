"""Interval estimates over few runs (Agarwal et al. 2021, "Deep RL at the Edge of the
Statistical Precipice"): the interquartile mean, its stratified-bootstrap confidence interval,
and the probability of improvement of one method over another.

Scores come as one 1-D array of run scores per task (tasks may have different numbers of runs).
A stratified bootstrap resamples the runs of each task with replacement, keeping the tasks; the
95 % interval is the 2.5th and 97.5th percentile of the statistic over
:data:`BOOTSTRAP_RESAMPLES` resamples drawn with :data:`BOOTSTRAP_SEED`, so the same scores give
the same interval. The numbers match ``rliable`` (``tests/envs/test_intervals.py``), which is not
a dependency.

>>> iqm([np.array([0.0, 1.0, 2.0, 100.0])])
1.5
>>> iqm_interval([np.array([1.0, 1.0])])
(1.0, (1.0, 1.0))
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

BOOTSTRAP_RESAMPLES = 10_000
"""Resamples of every bootstrap interval."""

BOOTSTRAP_SEED = 0
"""Seed of every bootstrap's generator: an interval depends only on its scores."""

CONFIDENCE = 0.95
"""Coverage of the intervals."""

TaskScores = Sequence[np.ndarray]
"""One float array ``(runs_t,)`` per task ``t``."""


def iqm(tasks: TaskScores) -> float:
    """The interquartile mean of all runs of all tasks: the mean of what is left after cutting
    ``floor(n / 4)`` of the ``n`` scores from each end (``scipy.stats.trim_mean(x, 0.25)``)."""
    return float(_trimmed_mean(np.concatenate(_checked(tasks))))


def iqm_interval(tasks: TaskScores) -> tuple[float, tuple[float, float]]:
    """``(iqm, (low, high))``: :func:`iqm` and its 95 % stratified-bootstrap interval."""
    resampled = np.concatenate(_resample(tasks, _generator()), axis=1)
    return iqm(tasks), _percentile_interval(_trimmed_mean(resampled))


def probability_of_improvement(x: TaskScores, y: TaskScores) -> float:
    """``P(X > Y) + P(X = Y) / 2`` for a run ``X`` of method x and a run ``Y`` of method y of
    the same task, averaged over tasks (the Mann-Whitney U statistic over ``runs_x * runs_y``).

    Args:
        x: method x's run scores, one array per task.
        y: method y's, for the same tasks in the same order.
    """
    x, y = _checked_pair(x, y)
    return float(np.mean([_pairwise_wins(a, b) for a, b in zip(x, y)]))


def probability_of_improvement_interval(
    x: TaskScores, y: TaskScores
) -> tuple[float, tuple[float, float]]:
    """``(value, (low, high))``: :func:`probability_of_improvement` and its 95 % interval,
    from the runs of x and of y resampled independently within each task."""
    x, y = _checked_pair(x, y)
    rng = _generator()
    resampled_x, resampled_y = _resample(x, rng), _resample(y, rng)
    per_task = [_pairwise_wins(a, b) for a, b in zip(resampled_x, resampled_y)]
    return probability_of_improvement(x, y), _percentile_interval(np.mean(per_task, axis=0))


def _trimmed_mean(scores: np.ndarray) -> np.ndarray:
    """The 25 % trimmed mean over the last axis: ``(..., n)`` to ``(...)``."""
    n = scores.shape[-1]
    cut = n // 4
    return np.sort(scores, axis=-1)[..., cut : n - cut].mean(axis=-1)


def _pairwise_wins(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``P(X > Y) + P(X = Y) / 2`` over all pairs: ``x (..., nx)``, ``y (..., ny)`` to ``(...)``."""
    difference = x[..., :, None] - y[..., None, :]
    return (difference > 0).mean(axis=(-2, -1)) + 0.5 * (difference == 0).mean(axis=(-2, -1))


def _resample(tasks: TaskScores, rng: np.random.Generator) -> list[np.ndarray]:
    """Each task's runs drawn with replacement: one ``(BOOTSTRAP_RESAMPLES, runs_t)`` per task."""
    resampled = []
    for scores in _checked(tasks):
        picks = rng.integers(0, scores.size, size=(BOOTSTRAP_RESAMPLES, scores.size))
        resampled.append(scores[picks])
    return resampled


def _percentile_interval(statistics: np.ndarray) -> tuple[float, float]:
    """The central :data:`CONFIDENCE` percentile interval of ``statistics (resamples,)``."""
    tail = 100 * (1 - CONFIDENCE) / 2
    low, high = np.percentile(statistics, [tail, 100 - tail])
    return float(low), float(high)


def _generator() -> np.random.Generator:
    return np.random.default_rng(BOOTSTRAP_SEED)


def _checked(tasks: TaskScores) -> list[np.ndarray]:
    """``tasks`` as float arrays, after checking that there is one or more, each 1-D and
    non-empty."""
    arrays = [np.asarray(scores, float) for scores in tasks]
    if not arrays or any(scores.ndim != 1 or scores.size == 0 for scores in arrays):
        raise ValueError(
            f"give one 1-D array of one or more run scores per task, got {list(tasks)!r}."
        )
    return arrays


def _checked_pair(x: TaskScores, y: TaskScores) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """:func:`_checked` ``x`` and ``y``, after checking that they hold the same number of tasks."""
    if len(x) != len(y):
        raise ValueError(
            f"compare the same tasks: got scores of {len(x)} and {len(y)} task(s); give one "
            "array of run scores per task, in the same task order, for both methods."
        )
    return _checked(x), _checked(y)
