"""Robustness curves: a policy's return along each shift's severity, and its robustness score
(the area under the normalised curve), with intervals and comparisons."""

import json

import numpy as np
import pytest

from mcgd_envs.evaluation import evaluate_under_shifts
from mcgd_envs.robustness import (
    evaluate_severities,
    format_robustness,
    robustness_improvement,
    robustness_scores,
)

from .test_evaluation import SPREAD, LandmarkSeeker, Zeros

SPREAD_REFERENCES = (153.8, 537.0)


def test_a_policy_whose_return_ignores_the_severity_scores_100_percent():
    # zero actions: no agent moves whatever its speed, so no shift changes the return
    results = evaluate_severities(
        SPREAD, Zeros(), [0.5, 1, 2], episodes=4, seeds=[0, 1], reference_returns=SPREAD_REFERENCES
    )
    for shift in ("attribute", "dropout"):
        returns = np.array([entry["per_seed"] for entry in results["curves"][shift]])
        assert np.all(returns == returns[0])
        assert results["robustness"][shift]["per_seed"] == [100.0, 100.0]


def test_the_score_is_the_area_under_the_normalised_curve_over_the_grid_width():
    curve = [{"per_seed": [10.0, 20.0]}, {"per_seed": [5.0, 10.0]}, {"per_seed": [0.0, 0.0]}]
    # n = 1, 0.5, 0 on severities 0, 1, 2: area 0.75 + 0.25 = 1 over a width of 2
    assert robustness_scores([0.0, 1.0, 2.0], curve) == [50.0, 50.0]
    with_random = [{"per_seed": [110.0]}, {"per_seed": [100.0]}]  # random level 100
    assert robustness_scores([0.0, 4.0], with_random, (100.0, 200.0)) == [50.0]
    assert robustness_scores([0.0], [{"per_seed": [3.0]}]) == [100.0]
    with pytest.raises(ValueError, match="equals the random level"):
        robustness_scores([0.0, 1.0], [{"per_seed": [100.0]}, {"per_seed": [1.0]}], (100.0, 2.0))


def test_severity_0_is_played_once_as_the_standard_world_and_1_is_the_shifted_one():
    results = evaluate_severities(SPREAD, LandmarkSeeker(), [1], episodes=3, seeds=[0, 1])
    plain = evaluate_under_shifts(SPREAD, LandmarkSeeker(), episodes=3, seeds=[0, 1])
    assert results["severities"] == [0.0, 1.0]  # 0 added
    for shift in ("attribute", "dropout"):
        standard, shifted = results["curves"][shift]
        assert standard["per_seed"] == plain["none"]["per_seed"]
        assert shifted["per_seed"] == plain[shift]["per_seed"]
    assert json.loads(json.dumps(results)) == results


def test_a_more_robust_policy_wins_the_comparison():
    sturdy = {"robustness": {"dropout": {"per_seed": [90.0, 91.0, 92.0]}}}
    fragile = {"robustness": {"dropout": {"per_seed": [40.0, 41.0, 42.0]}}}
    value, (low, high) = robustness_improvement(sturdy, fragile, "dropout")
    assert value == 1.0 and low == high == 1.0


def test_the_report_has_a_row_per_policy_and_the_comparisons():
    results = evaluate_severities(SPREAD, LandmarkSeeker(), [1, 2], episodes=2, seeds=[0, 1])
    report = format_robustness({"seeker": results, "again": results})
    assert report.count("| seeker |") == 2 and "| s = 0 | s = 1 | s = 2 |" in report
    assert "P(seeker more robust than again) = 0.50" in report


@pytest.mark.parametrize(
    ("severities", "shifts", "message"),
    [
        ([1, 0.5], ("dropout",), "increase without repeats"),
        ([-1], ("dropout",), "finite numbers >= 0"),
        ([1, 3], ("dropout",), "the dropout shift at severity 3: .*at most 2"),
        ([5], ("attribute",), r"the attribute shift at severity 5: .*\[0, 4\]"),
        ([1], ("none",), "grade the shifts"),
    ],
)
def test_a_bad_grid_is_refused_before_any_episode(severities, shifts, message):
    class Refuses:
        def reset(self, seed=None):
            raise AssertionError("no episode should be played")

        def act(self, observations):
            raise AssertionError("no episode should be played")

    with pytest.raises(ValueError, match=message):
        evaluate_severities(SPREAD, Refuses(), severities, shifts=shifts, episodes=2, seeds=[0])
