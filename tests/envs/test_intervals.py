"""Interval estimates: the IQM, its stratified-bootstrap interval and the probability of
improvement, by hand and against ``rliable``'s own functions."""

import numpy as np
import pytest

from mcgd_envs.intervals import (
    iqm,
    iqm_interval,
    probability_of_improvement,
    probability_of_improvement_interval,
)

SCORES = np.random.default_rng(3).normal(size=(5, 3))
"""Five runs (rows) of three tasks (columns), as rliable arranges them."""

OTHER = np.random.default_rng(4).normal(0.5, size=(5, 3))

RLIABLE_MISSING = "rliable is not installed: pip install -e '.[rliable]' in the checkout"


def tasks(scores: np.ndarray) -> list[np.ndarray]:
    return list(scores.T)


def test_iqm_drops_the_lowest_and_highest_quarter_of_all_runs():
    assert iqm([np.array([100.0, 1.0, 2.0, -50.0])]) == 1.5
    assert iqm([np.array([0.0, 1.0]), np.array([2.0, 3.0, 4.0, 5.0, 6.0, 7.0])]) == 3.5


def test_one_run_gives_its_score_as_iqm_and_interval():
    assert iqm_interval([np.array([4.0])]) == (4.0, (4.0, 4.0))


def test_the_interval_holds_the_iqm_and_is_the_same_every_time():
    value, (low, high) = iqm_interval(tasks(SCORES))
    assert low < value < high
    assert iqm_interval(tasks(SCORES)) == (value, (low, high))
    assert (low, high) == pytest.approx((-0.8561, 0.1223), abs=1e-4)


def test_clearly_separated_scores_improve_with_probability_one():
    better, worse = [np.array([10.0, 11.0, 12.0])], [np.array([1.0, 2.0])]
    assert probability_of_improvement_interval(better, worse) == (1.0, (1.0, 1.0))
    assert probability_of_improvement(worse, better) == 0.0


def test_identical_scores_improve_with_probability_one_half():
    assert probability_of_improvement(tasks(SCORES), tasks(SCORES)) == 0.5


def test_ties_count_one_half_and_tasks_are_averaged():
    x = [np.array([1.0, 2.0]), np.array([5.0])]
    y = [np.array([1.0, 0.0]), np.array([6.0])]
    # task 1: pairs (1>1 tie, 1>0, 2>1, 2>0) = 3.5 / 4; task 2: 0
    assert probability_of_improvement(x, y) == pytest.approx((3.5 / 4 + 0.0) / 2)


def test_different_task_counts_are_an_error():
    with pytest.raises(ValueError, match="compare the same tasks"):
        probability_of_improvement([np.array([1.0])], [np.array([1.0]), np.array([2.0])])


def test_a_task_without_runs_is_an_error():
    with pytest.raises(ValueError, match="one or more run scores per task"):
        iqm([np.array([1.0]), np.array([])])


def test_point_estimates_equal_rliables():
    metrics = pytest.importorskip("rliable.metrics", reason=RLIABLE_MISSING)
    assert iqm(tasks(SCORES)) == pytest.approx(metrics.aggregate_iqm(SCORES), abs=1e-12)
    assert probability_of_improvement(tasks(SCORES), tasks(OTHER)) == pytest.approx(
        metrics.probability_of_improvement(SCORES, OTHER), abs=1e-12
    )


def test_iqm_interval_matches_rliables_stratified_bootstrap():
    library = pytest.importorskip("rliable.library", reason=RLIABLE_MISSING)
    metrics = pytest.importorskip("rliable.metrics", reason=RLIABLE_MISSING)
    np.random.seed(0)  # rliable resamples with numpy's global generator
    _, intervals = library.get_interval_estimates(
        {"x": SCORES}, lambda scores: np.array([metrics.aggregate_iqm(scores)]), reps=4000
    )
    theirs = intervals["x"][:, 0]
    _, ours = iqm_interval(tasks(SCORES))
    assert ours == pytest.approx(theirs, abs=0.06)  # 6 % of the width: Monte Carlo error


def test_improvement_interval_matches_rliables_independent_stratified_bootstrap():
    library = pytest.importorskip("rliable.library", reason=RLIABLE_MISSING)
    metrics = pytest.importorskip("rliable.metrics", reason=RLIABLE_MISSING)
    np.random.seed(0)
    x, y = SCORES[:, :2], OTHER[:, :2]
    _, intervals = library.get_interval_estimates(
        {"p": [x, y]}, lambda a, b: np.array([metrics.probability_of_improvement(a, b)]), reps=600
    )
    theirs = intervals["p"][:, 0]
    _, ours = probability_of_improvement_interval(tasks(x), tasks(y))
    assert ours == pytest.approx(theirs, abs=0.1)  # at 600 resamples, a few steps of 1 / 50
