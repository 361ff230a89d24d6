"""``mcgd reproduce``: the suite's bookkeeping, its resumption and its report."""

import json

import numpy as np
import pytest

from mcgd_agent.experiments.report import comparison_lines, format_report
from mcgd_agent.experiments.reproduce import run_suite
from mcgd_agent.experiments.suites import Suite, TaskPlan
from mcgd_envs.evaluation import SHIFTS

TINY = Suite(
    "tiny",
    (TaskPlan("mcgd/Spread-v0", "expert", dataset_episodes=8, train_steps=6, eval_episodes=2),),
    methods=("mcgd", "bc"),
    seeds=(0, 1),
)


@pytest.fixture(scope="module")
def tiny_results(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    return out, run_suite(TINY, out, progress=False)


def test_every_method_has_every_shift_summarised_over_the_training_seeds(tiny_results):
    out, results = tiny_results
    methods = results["tasks"]["mcgd/Spread-v0"]["methods"]
    assert sorted(methods) == ["bc", "mcgd"]
    for method, by_shift in methods.items():
        for shift in SHIFTS:
            per_seed = by_shift[shift]["per_seed"]
            assert len(per_seed) == 2
            assert by_shift[shift]["mean"] == pytest.approx(np.mean(per_seed))
            assert by_shift[shift]["std"] == pytest.approx(np.std(per_seed))
            assert len(by_shift[shift]["normalized"]["per_seed"]) == 2
        for seed in (0, 1):
            evaluation = json.loads(
                (out / "spread" / f"{method}-seed{seed}" / "shift-eval.json").read_text()
            )
            assert evaluation["none"]["per_seed"] == [by_shift["none"]["per_seed"][seed]]


def test_a_rerun_reuses_the_finished_datasets_runs_and_evaluations(tiny_results):
    out, results = tiny_results
    stamps = {path: path.stat().st_mtime_ns for path in out.rglob("*") if path.is_file()}
    again = run_suite(TINY, out, progress=False)
    assert again["tasks"] == results["tasks"]
    assert {path: path.stat().st_mtime_ns for path in stamps} == stamps


def test_the_report_has_a_table_per_task_and_the_comparison(tiny_results):
    _, results = tiny_results
    report = format_report(results, "mcgd reproduce --suite tiny")
    assert "`mcgd reproduce --suite tiny`" in report
    assert "| mcgd | " in report and "| bc | " in report
    assert report.count("- mcgd/Spread-v0, ") == len(SHIFTS)


def _results(mcgd: float, bc: float, dql: float) -> dict:
    def cell(value):
        return {shift: {"mean": value, "std": 0.0, "per_seed": [value]} for shift in SHIFTS}

    methods = {"mcgd": cell(mcgd), "bc": cell(bc), "diffusion-ql": cell(dql)}
    return {"tasks": {"mcgd/Spread-v0": {"methods": methods}}}


def test_the_comparison_names_the_best_baseline_and_the_relative_difference():
    lines = comparison_lines(_results(mcgd=110.0, bc=100.0, dql=50.0))
    assert lines[0] == (
        "- mcgd/Spread-v0, none: MCGD 110.0 beats the best baseline, bc 100.0 (+10.0 %); "
        "Diffusion-QL 50.0 (+120.0 %)."
    )
    assert "in 3 of 3 task-shift cells" in lines[-1]


def test_the_comparison_says_so_when_mcgd_is_behind():
    lines = comparison_lines(_results(mcgd=-12.0, bc=-10.0, dql=-20.0))
    assert lines[0].startswith(
        "- mcgd/Spread-v0, none: MCGD -12.0 does not beat the best baseline, bc -10.0 (-20.0 %)"
    )
    assert "in 0 of 3 task-shift cells" in lines[-1]
