"""Scoring under shifts: the result schema, determinism, seeds and batches, and what the shifts
do to a policy."""

import importlib.metadata
import json

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs import evaluation
from mcgd_envs.evaluation import (
    SHIFTS,
    evaluate_under_shifts,
    format_markdown,
    format_table,
    normalized_scores,
    summarize,
)
from mcgd_envs.policies import EnvInfo, RandomPolicy

SPREAD = "mcgd/Spread-v0"


class LandmarkSeeker:
    """Agent i heads for landmark i (offsets at observation[4:10]); batched, deterministic."""

    def reset(self, seed=None):
        pass

    def act_batch(self, observations, states=None):
        offsets = np.stack([observations[:, i, 4 + 2 * i : 6 + 2 * i] for i in range(3)], axis=1)
        return np.clip(3 * offsets, -1, 1)


class Zeros:
    """Every agent sends the zero action; the one-environment form only."""

    def reset(self, seed=None):
        pass

    def act(self, observations):
        return {agent: np.zeros(2) for agent in observations}


def random_policy(env_id=SPREAD):
    return RandomPolicy(EnvInfo.of(env_id))


def zero_action_return(seed: int) -> float:
    """Team return of one Spread episode of zero actions, on the PettingZoo parallel env."""
    env = mcgd_envs.make_parallel(SPREAD)
    env.reset(seed=seed)
    total = 0.0
    while env.agents:
        _, rewards, *_ = env.step({agent: np.zeros(2) for agent in env.agents})
        total += np.mean(list(rewards.values()))
    return total


def test_results_have_mean_std_one_score_per_seed_and_metadata():
    results = evaluate_under_shifts(SPREAD, LandmarkSeeker(), episodes=8, seeds=[0, 1, 2])
    assert list(results) == [*SHIFTS, "metadata"]
    for shift in SHIFTS:
        assert set(results[shift]) == {"mean", "std", "iqm", "ci95", "per_seed", "per_episode"}
        assert len(results[shift]["per_seed"]) == 3
        episodes = np.array(results[shift]["per_episode"])  # (seeds, episodes)
        assert episodes.shape == (3, 8)
        np.testing.assert_allclose(episodes.mean(axis=1), results[shift]["per_seed"], rtol=1e-12)
        assert results[shift]["mean"] == pytest.approx(np.mean(results[shift]["per_seed"]))
        assert results[shift]["std"] == pytest.approx(np.std(results[shift]["per_seed"]))
    metadata = results["metadata"]
    assert metadata["env_id"] == SPREAD and metadata["policy"] == "LandmarkSeeker"
    assert (metadata["shifts"], metadata["episodes"], metadata["seeds"]) == (
        list(SHIFTS),
        8,
        [0, 1, 2],
    )
    assert metadata["reference_returns"] is None and metadata[
        "version"
    ] == importlib.metadata.version("mcgd-suite")
    assert json.loads(json.dumps(results)) == results


def test_a_seed_scores_the_mean_of_its_own_episodes():
    results = evaluate_under_shifts(SPREAD, Zeros(), shifts=["none"], episodes=3, seeds=[0, 2])
    expected = [np.mean([zero_action_return(3 * seed + e) for e in range(3)]) for seed in (0, 2)]
    assert results["none"]["per_seed"] == pytest.approx(expected, rel=1e-5)


def test_the_random_policy_gives_the_same_scores_for_the_same_seeds():
    first = evaluate_under_shifts(
        "mcgd/Tag-v0", random_policy("mcgd/Tag-v0"), episodes=4, seeds=[3]
    )
    second = evaluate_under_shifts(
        "mcgd/Tag-v0", random_policy("mcgd/Tag-v0"), episodes=4, seeds=[3]
    )
    assert all(first[shift] == second[shift] for shift in SHIFTS)


def test_different_seeds_give_different_scores():
    results = evaluate_under_shifts(SPREAD, random_policy(), episodes=4, seeds=[0, 1])
    for shift in SHIFTS:
        assert results[shift]["per_seed"][0] != results[shift]["per_seed"][1]


def test_the_policy_is_reset_with_each_seed():
    class RecordingRandom(RandomPolicy):
        def __init__(self, env):
            self.seeds = []
            super().__init__(env)

        def reset(self, seed=None):
            self.seeds.append(seed)
            super().reset(seed)

    policy = RecordingRandom(EnvInfo.of(SPREAD))
    evaluate_under_shifts(SPREAD, policy, shifts=["none", "dropout"], episodes=2, seeds=[4, 9])
    assert policy.seeds == [None, 4, 9, 4, 9]


def test_many_episodes_run_in_batches_with_the_same_scores(monkeypatch):
    whole = evaluate_under_shifts(SPREAD, LandmarkSeeker(), episodes=7, seeds=[1])
    monkeypatch.setattr(evaluation, "MAX_WORLDS", 3)
    batched = evaluate_under_shifts(SPREAD, LandmarkSeeker(), episodes=7, seeds=[1])
    for shift in SHIFTS:
        assert batched[shift]["per_seed"] == pytest.approx(whole[shift]["per_seed"], rel=1e-6)


def test_reference_returns_add_normalised_scores():
    results = evaluate_under_shifts(
        SPREAD, LandmarkSeeker(), episodes=4, seeds=[0, 1], reference_returns=(150.0, 550.0)
    )
    for shift in SHIFTS:
        expected = [100 * (score - 150) / 400 for score in results[shift]["per_seed"]]
        assert results[shift]["normalized"]["per_seed"] == pytest.approx(expected)
        assert results[shift]["normalized"]["mean"] == pytest.approx(np.mean(expected))
    assert results["metadata"]["reference_returns"] == {"random": 150.0, "expert": 550.0}


def test_normalised_scores_put_random_at_0_and_expert_at_100():
    assert normalized_scores([10.0, 30.0, 50.0], (10.0, 30.0)) == [0.0, 100.0, 200.0]


def test_a_dropped_agent_costs_a_coordinated_policy_return():
    results = evaluate_under_shifts(SPREAD, LandmarkSeeker(), episodes=64, seeds=[0, 1])
    assert results["dropout"]["mean"] < results["none"]["mean"] - 20


def test_shift_options_reach_their_shift_and_the_metadata():
    late = {"dropout": {"dropout_step": 20}}
    arguments = {"shifts": ["none", "dropout"], "episodes": 32, "seeds": [0]}
    early = evaluate_under_shifts(SPREAD, LandmarkSeeker(), **arguments)
    results = evaluate_under_shifts(SPREAD, LandmarkSeeker(), shift_options=late, **arguments)
    assert results["none"] == early["none"]
    assert early["dropout"]["mean"] < results["dropout"]["mean"] < results["none"]["mean"]
    assert results["metadata"]["shift_options"] == late


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"attribute": {"ranges": {}}}, "not a shift evaluated here"),
        ({"dropout": {"unit": "joint"}}, "this world has no joints to drop"),
        ({"dropout": {"step": 3}}, r"no option\(s\) \['step'\]"),
    ],
)
def test_bad_shift_options_are_clear_errors_before_any_episode(options, message):
    with pytest.raises(ValueError, match=message):
        evaluate_under_shifts(
            SPREAD, LandmarkSeeker(), shifts=["none", "dropout"], shift_options=options
        )


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"shifts": ["gravity"]}, r"unknown shift\(s\) \['gravity'\]"),
        ({"shifts": []}, "no shift given"),
        ({"episodes": 0}, "episodes must be at least 1"),
        ({"seeds": [0, -1]}, "non-negative seeds"),
        ({"seeds": []}, "non-negative seeds"),
        ({"reference_returns": (5.0, 5.0)}, "reference returns are equal"),
    ],
)
def test_bad_arguments_are_clear_errors(arguments, message):
    with pytest.raises(ValueError, match=message):
        evaluate_under_shifts(SPREAD, LandmarkSeeker(), **arguments)


def test_an_id_that_fixes_a_shift_is_an_error_naming_its_base_id():
    with pytest.raises(ValueError, match="evaluate its base id 'mcgd/Tag-v0'"):
        evaluate_under_shifts("mcgd/Tag-Dropout-v0", random_policy("mcgd/Tag-v0"))


def test_table_has_one_row_per_policy_and_one_column_per_shift():
    result = summarize([0.5, 1.5])
    table = format_table(SPREAD, {"x": {"none": result, "dropout": result, "metadata": {}}})
    assert table.splitlines()[0] == "| mcgd/Spread-v0 | none | dropout |"
    cell = "1.0 ± 0.5, IQM 1.0 [0.5, 1.5]"
    assert table.splitlines()[-1] == f"| x | {cell} | {cell} |"


def test_a_summary_holds_the_iqm_of_the_seeds_and_its_bootstrap_interval():
    summary = summarize([4.0, 0.0, 1.0, 2.0, 3.0, 100.0, -50.0, 5.0])
    assert summary["mean"] == pytest.approx(65 / 8)
    assert summary["iqm"] == pytest.approx(2.5)  # the middle four: 1, 2, 3, 4
    low, high = summary["ci95"]
    assert low < 2.5 < high and summary == summarize(summary["per_seed"])


def test_markdown_report_holds_every_shift_and_the_normalised_row():
    results = evaluate_under_shifts(
        SPREAD, LandmarkSeeker(), episodes=2, seeds=[0], reference_returns=(150.0, 550.0)
    )
    report = format_markdown({"seeker": results})
    header = next(line for line in report.splitlines() if line.startswith("| mcgd/Spread-v0"))
    assert header == "| mcgd/Spread-v0 | none | attribute | dropout |"
    normalized = next(line for line in report.splitlines() if "(normalised)" in line)
    means = [f"{results[s]['normalized']['mean']:.1f}" for s in SHIFTS]
    cells = [f"{mean} ± 0.0, IQM {mean} [{mean}, {mean}]" for mean in means]  # one seed
    assert normalized == "| seeker (normalised) | " + " | ".join(cells) + " |"
    assert "random 150.0 and expert 550.0" in report and "over 2 episodes" in report
