"""Scoring under shifts: the result schema, determinism, and what the shifts do to a policy."""

import numpy as np
import pytest

from mcgd_envs.evaluation import SHIFTS, evaluate_under_shifts, format_table
from mcgd_envs.rollout import uniform_random_policy


def landmark_seeker(observations, states):
    """Agent i heads for landmark i (offsets at observation[4:10])."""
    offsets = np.stack([observations[:, i, 4 + 2 * i : 6 + 2 * i] for i in range(3)], axis=1)
    return np.clip(3 * offsets, -1, 1)


def test_results_have_mean_std_and_one_score_per_seed():
    results = evaluate_under_shifts("mcgd/Spread-v0", landmark_seeker, episodes=8, seeds=[0, 1, 2])
    assert list(results) == list(SHIFTS)
    for result in results.values():
        assert len(result["per_seed"]) == 3
        assert result["mean"] == pytest.approx(np.mean(result["per_seed"]))
        assert result["std"] == pytest.approx(np.std(result["per_seed"]))


def test_same_seeds_give_the_same_scores():
    first = evaluate_under_shifts("mcgd/Tag-v0", uniform_random_policy(2, 5), episodes=4, seeds=[3])
    second = evaluate_under_shifts(
        "mcgd/Tag-v0", uniform_random_policy(2, 5), episodes=4, seeds=[3]
    )
    assert first == second


def test_a_dropped_agent_costs_a_coordinated_policy_return():
    results = evaluate_under_shifts("mcgd/Spread-v0", landmark_seeker, episodes=64, seeds=[0, 1])
    assert results["dropout"]["mean"] < results["none"]["mean"] - 20


def test_unknown_shift_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown shift"):
        evaluate_under_shifts("mcgd/Spread-v0", landmark_seeker, shifts=["gravity"])


def test_table_has_one_row_per_policy_and_one_column_per_shift():
    result = {"mean": 1.0, "std": 0.5, "per_seed": [1.0]}
    table = format_table("mcgd/Spread-v0", {"x": {"none": result, "dropout": result}})
    assert table.splitlines()[0] == "| mcgd/Spread-v0 | none | dropout |"
    assert table.splitlines()[-1] == "| x | 1.0 ± 0.5 | 1.0 ± 0.5 |"
