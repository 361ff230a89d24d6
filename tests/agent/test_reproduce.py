"""``mcgd reproduce``: the suite's bookkeeping, its resumption and its report."""

import json

import numpy as np
import pytest

from mcgd_agent.experiments.report import aggregates, comparison_lines, format_report
from mcgd_agent.experiments.reproduce import run_suite
from mcgd_envs.evaluation import SHIFTS, summarize

from .agent_testing import TINY_SUITE as TINY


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


def test_a_folder_of_evaluations_alone_resumes_without_training_again(tiny_results, tmp_path):
    import shutil

    out, results = tiny_results
    kept = tmp_path / "kept"
    shutil.copytree(out, kept, ignore=shutil.ignore_patterns("*.h5", "*.pt", "*.sha256.json"))
    stamps = {path: path.stat().st_mtime_ns for path in kept.rglob("*") if path.is_file()}
    again = run_suite(TINY, kept, progress=False)
    assert again["tasks"] == results["tasks"]
    assert not list(kept.rglob("*.pt"))
    assert {path: path.stat().st_mtime_ns for path in stamps} == stamps


def test_stacked_seeds_score_each_seed_as_its_run_alone(tiny_results, tmp_path):
    _, results = tiny_results
    stacked = run_suite(TINY, tmp_path, progress=False, stack_seeds=True)
    for method, by_shift in results["tasks"]["mcgd/Spread-v0"]["methods"].items():
        for shift, summary in by_shift.items():
            found = stacked["tasks"]["mcgd/Spread-v0"]["methods"][method][shift]["per_seed"]
            assert found == pytest.approx(summary["per_seed"], rel=1e-3), (method, shift)


def test_the_training_time_is_summed_from_every_runs_timing_even_when_reused(tiny_results):
    out, results = tiny_results
    timings = [json.loads(path.read_text())["train_seconds"] for path in out.rglob("timing.json")]
    assert len(timings) == 4 and all(seconds > 0 for seconds in timings)
    assert results["train_seconds"] == pytest.approx(sum(timings))
    again = run_suite(TINY, out, progress=False)
    assert again["train_seconds"] == pytest.approx(sum(timings))
    assert again["seconds"] < results["seconds"]
    hours = f"the runs trained for {sum(timings) / 3600:.1f} CPU-hours in all"
    assert hours in format_report(again, "mcgd reproduce --suite tiny")


def test_the_report_has_a_table_per_task_and_the_comparison(tiny_results):
    _, results = tiny_results
    report = format_report(results, "mcgd reproduce --suite tiny")
    assert "`mcgd reproduce --suite tiny`" in report
    assert f"{results['cpu_count']} CPU cores, 1 worker, in " in report
    two_workers = format_report({**results, "workers": 2}, "mcgd reproduce --suite tiny")
    assert f"{results['cpu_count']} CPU cores, 2 workers, in " in two_workers
    assert "| mcgd | " in report and "| bc | " in report
    assert report.count("- mcgd/Spread-v0, ") == len(SHIFTS)
    assert "| MCGD over | none | attribute | dropout |" in report


def test_every_cell_carries_the_iqm_and_its_interval(tiny_results):
    _, results = tiny_results
    for by_shift in results["tasks"]["mcgd/Spread-v0"]["methods"].values():
        for shift in SHIFTS:
            low, high = by_shift[shift]["ci95"]
            assert low <= by_shift[shift]["iqm"] <= high
            assert [low, high] == [
                min(by_shift[shift]["per_seed"]),
                max(by_shift[shift]["per_seed"]),
            ]


def _results(mcgd: list[float], bc: list[float], dql: list[float]) -> dict:
    def cell(per_seed):
        return {shift: summarize(per_seed) for shift in SHIFTS}

    methods = {"mcgd": cell(mcgd), "bc": cell(bc), "diffusion-ql": cell(dql)}
    return {"tasks": {"mcgd/Spread-v0": {"methods": methods}}}


def test_the_comparison_names_the_winner_only_where_the_intervals_do_not_overlap():
    lines = comparison_lines(_results(mcgd=[110.0, 111.0], bc=[100.0, 101.0], dql=[50.0, 51.0]))
    assert lines[0] == (
        "- mcgd/Spread-v0, none: MCGD 110.5 [110.0, 111.0] against the best baseline, "
        "bc 100.5 [100.0, 101.0] (+10.0 %): MCGD ahead; Diffusion-QL 50.5 [50.0, 51.0] "
        "(+118.8 %): MCGD ahead."
    )
    assert "ahead of the best baseline in 3 of 3 task-shift cells and behind it in 0" in lines[-1]


def test_overlapping_intervals_are_no_difference_shown_even_with_a_higher_mean():
    lines = comparison_lines(_results(mcgd=[90.0, 130.0], bc=[100.0, 101.0], dql=[50.0, 51.0]))
    assert lines[0].startswith(
        "- mcgd/Spread-v0, none: MCGD 110.0 [90.0, 130.0] against the best baseline, "
        "bc 100.5 [100.0, 101.0] (+9.5 %): no difference shown;"
    )
    assert "in 0 of 3 task-shift cells and behind it in 0; the other 3 show no" in lines[-1]


def test_the_comparison_says_so_when_mcgd_is_behind():
    lines = comparison_lines(_results(mcgd=[-12.0, -13.0], bc=[-10.0, -9.0], dql=[-20.0, -21.0]))
    assert lines[0].startswith(
        "- mcgd/Spread-v0, none: MCGD -12.5 [-13.0, -12.0] against the best baseline, "
        "bc -9.5 [-10.0, -9.0] (-31.6 %): MCGD behind"
    )
    assert "in 0 of 3 task-shift cells and behind it in 3" in lines[-1]


def test_aggregates_give_mcgd_probability_one_over_a_baseline_it_always_beats():
    results = _results(mcgd=[110.0, 111.0], bc=[100.0, 101.0], dql=[110.0, 111.0])
    by_shift = aggregates(results)
    improvement = by_shift["dropout"]["probability_of_improvement"]
    assert improvement["bc"] == {"value": 1.0, "ci95": [1.0, 1.0], "tasks": 1}
    assert improvement["diffusion-ql"]["value"] == 0.5
    assert by_shift["none"]["normalized"] == {}


def test_aggregates_take_the_iqm_of_the_normalised_scores_of_every_task():
    results = _results(mcgd=[0.0], bc=[0.0], dql=[0.0])
    tasks = {}
    for env_id, normalized in (("a", [0.0, 10.0, 20.0, 30.0]), ("b", [40.0, 50.0, 60.0, 70.0])):
        by_shift = {
            shift: {**summarize([1.0] * 4), "normalized": summarize(normalized)} for shift in SHIFTS
        }
        tasks[env_id] = {"methods": {"mcgd": by_shift}}
    results["tasks"] = tasks
    entry = aggregates(results)["none"]["normalized"]["mcgd"]
    assert entry["iqm"] == pytest.approx(35.0) and entry["mean"] == pytest.approx(35.0)
    assert entry["tasks"] == 2 and entry["ci95"][0] < 35.0 < entry["ci95"][1]


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--device", "cuda"], "finds no CUDA device"),
        (["--gpus-per-run", "-1"], "--gpus-per-run must be 0 or more"),
    ],
    ids=["cuda-without-cuda", "negative-gpus"],
)
def test_device_options_that_cannot_run_are_one_line_before_any_work(
    tmp_path, capsys, arguments, message
):
    import torch

    from mcgd_agent.commands.cli import main

    if arguments[0] == "--device" and torch.cuda.is_available():
        pytest.skip("CUDA exists here")
    out = tmp_path / "out"
    command = ["reproduce", "--out", str(out), "--report", str(tmp_path / "r.md"), *arguments]
    assert main(command) == 2
    assert message in capsys.readouterr().err
    assert not out.exists() or list(out.iterdir()) == []


def test_a_sweep_trains_its_variants_scores_only_its_worlds_and_logs_curves(tmp_path):
    import dataclasses

    from mcgd_agent.experiments.suites import Variant

    plan = dataclasses.replace(TINY.tasks[0], train_steps=4, eval_every=2)
    sweep = dataclasses.replace(
        TINY,
        name="sweep",
        tasks=(plan,),
        methods=("mcgd-q0", "bc"),
        seeds=(0,),
        variants={"mcgd-q0": Variant("mcgd", {"q_weight": 0.0, "hidden_dim": 32})},
        shifts=("none",),
    )
    results = run_suite(sweep, tmp_path, progress=False)
    run = tmp_path / "spread" / "mcgd-q0-seed0"
    config = json.loads((run / "config.json").read_text())
    assert (config["algo"], config["q_weight"], config["hidden_dim"]) == ("mcgd", 0.0, 32)
    evaluations = [
        record["step"]
        for record in map(json.loads, (run / "progress.jsonl").read_text().splitlines())
        if record["kind"] == "eval"
    ]
    assert evaluations == [2, 4]
    methods = results["tasks"]["mcgd/Spread-v0"]["methods"]
    assert {method: sorted(by_shift) for method, by_shift in methods.items()} == {
        "mcgd-q0": ["none"],
        "bc": ["none"],
    }
    assert results["shifts"] == ["none"] and list(results["aggregates"]) == ["none"]
    assert results["configs"]["mcgd-q0"] == {
        "algo": "mcgd",
        "config": {"q_weight": 0.0, "hidden_dim": 32},
    }
    report = format_report(results, "mcgd reproduce --suite sweep.json")
    assert "| method | none |" in report and "attribute" not in report
    assert "mcgd-q0: mcgd with `q_weight` 0.0, `hidden_dim` 32" in report


def test_a_suites_dataset_records_the_command_that_regenerates_it(tiny_results, tmp_path):
    import shlex

    import data_tools
    from mcgd_agent.commands.cli import main

    out, _ = tiny_results
    made = data_tools.load(out / "spread" / "expert.h5")
    command = made.metadata.created_by
    assert (
        command
        == "mcgd data generate mcgd/Spread-v0 --quality expert --episodes 8 --seed 0 -o expert.h5"
    )
    arguments = shlex.split(command)[1:]
    arguments[arguments.index("-o") + 1] = str(tmp_path / "expert.h5")
    assert main([*arguments, "--quiet"]) == 0
    again = data_tools.load(tmp_path / "expert.h5")
    for name in ("observations", "actions", "rewards"):
        np.testing.assert_array_equal(
            np.asarray(getattr(again, name)), np.asarray(getattr(made, name))
        )


def test_a_suites_omar_on_particle_tasks_starts_from_its_authors_settings_and_says_so(tmp_path):
    from mcgd_agent.experiments.suites import Suite, TaskPlan, Variant

    plan = TaskPlan("mcgd/Spread-v0", "expert", dataset_episodes=4, train_steps=2, eval_episodes=1)
    suite = Suite(
        "omar-tiny",
        (plan,),
        methods=("mcgd", "omar-narrow"),
        seeds=(0,),
        variants={"omar-narrow": Variant("omar", {"critic_hidden_dim": 16})},
        shifts=("none",),
    )
    results = run_suite(suite, tmp_path, progress=False)
    config = json.loads((tmp_path / "spread" / "omar-narrow-seed0" / "config.json").read_text())
    assert (config["actor_hidden_dim"], config["actor_lr"], config["gamma"]) == (64, 0.01, 0.95)
    assert config["critic_hidden_dim"] == 16
    report = format_report(results, "mcgd reproduce --suite omar.json")
    assert "omar-narrow: omar with `critic_hidden_dim` 16" in report
    assert "On the mpe data omar's defaults are its authors' for that kind: " in report
    assert "`actor_lr` 0.01" in report


def test_the_mixed_suite_is_the_papers_imperfect_data_with_every_method_and_shift():
    from data_tools.behavior.levels import levels_of
    from mcgd_agent.experiments.suites import METHODS, SUITES

    mixed = SUITES["mixed"]
    tasks = {(plan.env_id, plan.quality) for plan in mixed.tasks}
    assert tasks == {
        ("mcgd/Spread-v0", "medium-replay"),
        ("mcgd/Tag-v0", "medium-replay"),
        ("mcgd/World-v0", "medium-replay"),
        ("mcgd/HalfCheetah-2x3-v0", "medium"),
    }
    assert all(plan.quality in levels_of(plan.env_id) for plan in mixed.tasks)
    assert all(plan.train_steps >= 10_000 and plan.eval_every > 0 for plan in mixed.tasks)
    assert mixed.methods == METHODS and len(mixed.seeds) >= 3 and mixed.shifts == SHIFTS
    assert mixed.severities[0] > 0 and 1.0 in mixed.severities  # curves through today's shift


def test_a_suite_with_severities_scores_every_run_along_them_and_reports_the_robustness(
    tmp_path,
):
    import dataclasses

    from mcgd_agent.experiments.suite_jobs import ROBUSTNESS_NAME, robustness_pictures, run_path

    suite = dataclasses.replace(TINY, shifts=("none", "dropout"), severities=(0.5, 1.0))
    results = run_suite(suite, tmp_path, progress=False)
    assert results["severities"] == [0.5, 1.0]
    plan = suite.tasks[0]
    robustness = results["tasks"][plan.env_id]["robustness"]
    for method in suite.methods:
        for seed in suite.seeds:
            curves = json.loads(
                (run_path(plan, method, seed, tmp_path) / ROBUSTNESS_NAME).read_text()
            )
            assert curves["severities"] == [0.0, 0.5, 1.0] and list(curves["curves"]) == ["dropout"]
            standard = json.loads(
                (run_path(plan, method, seed, tmp_path) / "shift-eval.json").read_text()
            )
            assert curves["curves"]["dropout"][0]["per_seed"] == standard["none"]["per_seed"]
            assert curves["curves"]["dropout"][2]["per_seed"] == standard["dropout"]["per_seed"]
        assert len(robustness[method]["dropout"]["per_seed"]) == 2
        assert len(robustness[method]["dropout"]["curve"]) == 3
        points = robustness[method]["dropout"]["points"]  # each severity over the two seeds
        seed_means = [
            [
                json.loads((run_path(plan, method, seed, tmp_path) / ROBUSTNESS_NAME).read_text())[
                    "curves"
                ]["dropout"][index]["mean"]
                for seed in suite.seeds
            ]
            for index in range(3)
        ]
        assert [point["per_seed"] for point in points] == seed_means
        assert robustness[method]["dropout"]["curve"] == pytest.approx(
            [sum(means) / 2 for means in seed_means]
        )
    report = format_report(results, "mcgd reproduce --suite tiny")
    assert "Robustness along severities 0.5, 1" in report
    assert "- dropout: P(MCGD more robust than bc) = " in report
    (picture,) = robustness_pictures(results, tmp_path)
    assert picture == tmp_path / plan.slug / "robustness.png"
    assert picture.read_bytes().startswith(b"\x89PNG")


def spread_suite_file(folder, eval_episodes=1, **fields):
    """A suite file of seconds in ``folder``: MCGD and BC, seeds 0 and 1, 8 Spread expert
    episodes, 6 training steps; ``fields`` replace the suite's own."""
    task = {
        "env_id": "mcgd/Spread-v0",
        "quality": "expert",
        "dataset_episodes": 8,
        "train_steps": 6,
        "eval_episodes": eval_episodes,
    }
    suite = {"name": "tiny-file", "methods": ["mcgd", "bc"], "seeds": [0, 1], "tasks": [task]}
    path = folder / "suite.json"
    path.write_text(json.dumps(suite | fields))
    return path


@pytest.mark.parametrize(
    ("severities", "shifts", "message"),
    [([1, 0.5], None, "must be increasing numbers >= 0"), ([1], ["none"], "add 'attribute'")],
)
def test_a_suite_file_refuses_bad_severities(tmp_path, severities, shifts, message):
    from mcgd_agent.experiments.suites import load_suite

    changes = {"severities": severities} | ({} if shifts is None else {"shifts": shifts})
    with pytest.raises(ValueError, match=message):
        load_suite(spread_suite_file(tmp_path, methods=["bc"], seeds=[0], **changes))


def test_the_command_writes_every_episode_in_marl_evals_layout(tmp_path, capsys):
    from mcgd_agent.commands.cli import main

    path = spread_suite_file(tmp_path, shifts=["none", "dropout"], eval_episodes=3)
    out, report = tmp_path / "out", tmp_path / "report.md"
    arguments = ["reproduce", "--suite", str(path), "--out", str(out), "--report", str(report)]
    assert main([*arguments, "--no-progress"]) == 0
    assert "MARL-eval's layout" in capsys.readouterr().out
    layout = json.loads((out / "marl-eval.json").read_text())
    results = json.loads((out / "results.json").read_text())
    assert list(layout) == ["mcgd"] and sorted(layout["mcgd"]) == ["spread", "spread_dropout"]
    for task, shift in (("spread", "none"), ("spread_dropout", "dropout")):
        for method in ("mcgd", "bc"):
            runs = layout["mcgd"][task][method]
            assert sorted(runs) == ["run_0", "run_1"]
            episodes = results["tasks"]["mcgd/Spread-v0"]["methods"][method][shift]["per_episode"]
            for seed, returns in enumerate(episodes):
                run = runs[f"run_{seed}"]
                assert run["absolute_metrics"]["return"] == returns and len(returns) == 3
                assert run["step_0"] == {"step_count": 6, "return": returns}
    metrics = pytest.importorskip("rliable.metrics", reason="rliable: pip install -e '.[rliable]'")
    scores = np.array(  # (runs, tasks): each run's mean return, as rliable takes them
        [
            [
                np.mean(layout["mcgd"][task]["bc"][f"run_{seed}"]["absolute_metrics"]["return"])
                for task in ("spread", "spread_dropout")
            ]
            for seed in (0, 1)
        ]
    )
    ours = [
        results["tasks"]["mcgd/Spread-v0"]["methods"]["bc"][s]["per_seed"]
        for s in ("none", "dropout")
    ]
    np.testing.assert_allclose(scores, np.array(ours).T, rtol=1e-12)
    from mcgd_envs.intervals import iqm

    assert metrics.aggregate_iqm(scores) == pytest.approx(iqm(list(scores.T)), rel=1e-12)


def test_marl_eval_names_each_run_by_its_own_training_seed():
    from mcgd_agent.experiments.marl_eval import marl_eval_layout

    summary = {"per_seed": [5.0], "per_episode": [[4.0, 6.0]], "seeds": [2]}  # seeds 0, 1 failed
    task = {
        "plan": {"env_id": "mcgd/Tag-v0", "train_steps": 10},
        "methods": {"bc": {"none": summary}},
    }
    layout = marl_eval_layout({"seeds": [0, 1, 2], "tasks": {"mcgd/Tag-v0": task}})
    assert layout == {
        "mcgd": {
            "tag": {
                "bc": {
                    "run_2": {
                        "step_0": {"step_count": 10, "return": [4.0, 6.0]},
                        "absolute_metrics": {"return": [4.0, 6.0]},
                    }
                }
            }
        }
    }


def test_a_suite_scores_its_runs_on_start_states_its_dataset_never_visited(tiny_results):
    import data_tools
    from mcgd_agent.experiments.suite_jobs import (
        EVAL_NAME,
        EVALUATION_SEED_OFFSET,
        dataset_path,
        run_path,
    )

    out, _ = tiny_results
    plan = TINY.tasks[0]
    data_seeds = set(data_tools.load(dataset_path(plan, out)).episodes.seed.tolist())
    for seed in TINY.seeds:
        scored = json.loads((run_path(plan, "bc", seed, out) / EVAL_NAME).read_text())
        (evaluation_seed,) = scored["metadata"]["seeds"]
        assert evaluation_seed == seed + EVALUATION_SEED_OFFSET
        episodes = scored["metadata"]["episodes"]
        starts = set(range(evaluation_seed * episodes, (evaluation_seed + 1) * episodes))
        assert not starts & data_seeds and len(data_seeds) == plan.dataset_episodes
