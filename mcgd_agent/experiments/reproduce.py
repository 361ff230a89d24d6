"""``mcgd reproduce``: methods x tasks x shifts, several seeds, from datasets it generates, into a
Markdown report (``docs/results.md``).

For every task of a suite the command generates the dataset (the shipped behaviour level, seed
0), trains every method on it once per seed (``mcgd train`` with that seed), and scores each
trained policy with :func:`mcgd_envs.evaluation.evaluate_under_shifts` in the standard, the
attribute-shifted and the dropout worlds (evaluation seed = training seed + 1,000,000: start
states the dataset never visited, ``suite_jobs.EVALUATION_SEED_OFFSET``). A cell of the report
is the mean and standard deviation over the training seeds of the per-seed mean team return.

Everything lands in ``--out``: ``<task>/<quality>.h5``, ``<task>/<method>-seed<s>/`` (the run
directory) and, beside each run, ``shift-eval.json``. A rerun skips what is finished (a
dataset on disk, a run at its last step, an evaluation on disk), so an interrupted suite
continues where it stopped.
"""

from __future__ import annotations

import dataclasses
import datetime
import importlib.util
import json
import os
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from mcgd_agent.base.device import resolve_device
from mcgd_agent.experiments.report import (
    aggregates,
    combine_seeds,
)
from mcgd_agent.experiments.suite_jobs import (
    EVAL_NAME,
    dataset_path,
    evaluate,
    make_dataset,
    robustness_of_runs,
    run_groups,
    run_path,
    train,
)
from mcgd_agent.experiments.suites import Suite
from mcgd_envs.package_version import install_line, package_version


def run_suite(
    suite: Suite,
    out: Path,
    progress: bool = True,
    workers: int = 1,
    address: str | None = None,
    device: str = "cpu",
    gpus_per_run: float = 0.0,
    stack_seeds: bool = False,
) -> dict[str, Any]:
    """Generates, trains and evaluates everything of ``suite`` under ``out``: in this process
    with ``workers=1`` and no ``address``, else on Ray (:mod:`~mcgd_agent.experiments.ray_suite`),
    with the same numbers (every job depends only on its seeds). ``device`` is where training
    runs and trained policies act; on Ray each training run and evaluation asks for
    ``gpus_per_run`` of a GPU. With ``stack_seeds`` the seeds of a task and method train as one
    stack in one job (:func:`~mcgd_agent.experiments.suite_jobs.train`), each seed's numbers
    its run alone's up to float rounding.

    Returns:
        ``{"suite", "shifts", "configs" (each method's algorithm and changed config fields),
        "seeds", "package_version", "date", "cpu_count", "workers", "seconds" (this call),
        "train_seconds" (the runs' training time, summed over runs and over every call that
        trained them),
        "tasks": {env_id: {"plan", "dataset", "reference_returns", "methods": {method: {shift:
        summary}}}}, "errors": [...], "aggregates": {...}}``, each summary the
        :func:`mcgd_envs.evaluation.summarize` of the per-seed scores in seed order (plus
        ``"normalized"``); a method none of whose seeds finished is left out of its task,
        ``errors`` names every task that failed, and ``aggregates`` holds
        :func:`~mcgd_agent.experiments.report.aggregates` of the rest.
    """
    from data_tools.generation.generate import reference_returns

    started = time.perf_counter()
    if (workers > 1 or address is not None) and importlib.util.find_spec("ray") is None:
        raise ValueError(
            "--workers above 1 and --ray-address run the suite on Ray, which is not installed; "
            f"{install_line('ray')}, or run with --workers 1."
        )
    here = resolve_device(device)  # CUDA asked for where there is none: one line, before work
    if gpus_per_run < 0:
        raise ValueError(f"--gpus-per-run must be 0 or more, got {gpus_per_run}.")
    if workers == 1 and address is None:
        evaluations, errors = _run_here(suite, out, progress, here, stack_seeds), []
    else:
        from mcgd_agent.experiments.ray_suite import run_on_ray

        evaluations, errors = run_on_ray(  # the name: each worker resolves it where it runs
            suite, out, workers, address, progress, device, gpus_per_run, stack_seeds
        )
    tasks = {}
    for plan in suite.tasks:
        methods = {}
        for method in suite.methods:
            by_seed = evaluations.get((plan.env_id, method), {})
            if by_seed:
                methods[method] = combine_seeds(
                    [by_seed[seed] for seed in sorted(by_seed)], sorted(by_seed)
                )
        tasks[plan.env_id] = {
            "plan": dataclasses.asdict(plan),
            "dataset": dataset_path(plan, out).relative_to(out).as_posix(),
            "reference_returns": list(reference_returns(plan.env_id)),
            "methods": methods,
        }
        if suite.severities:
            tasks[plan.env_id]["robustness"] = robustness_of_runs(plan, suite, out)
    results = {
        "suite": suite.name,
        "shifts": list(suite.shifts),
        **({"severities": list(suite.severities)} if suite.severities else {}),
        "configs": {method: dataclasses.asdict(suite.variant(method)) for method in suite.methods},
        "seeds": list(suite.seeds),
        "package_version": package_version(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
        "cpu_count": os.cpu_count(),
        "workers": "cluster" if address is not None else workers,
        "seconds": time.perf_counter() - started,
        "train_seconds": _train_seconds(suite, out),
        "tasks": tasks,
        "errors": errors,
    }
    results["aggregates"] = aggregates(results)
    return results


def _run_here(
    suite: Suite, out: Path, progress: bool, device: str, stack_seeds: bool = False
) -> dict[tuple[str, str], dict[int, dict]]:
    """Every job of ``suite`` one after the other in this process, in ``out`` itself; a run
    whose evaluation is there is not trained again (its checkpoint may be gone: a suite folder
    kept in git holds only configs, logs and evaluations)."""
    for plan in suite.tasks:
        make_dataset(plan, out, progress)
    evaluations: dict[tuple[str, str], dict[int, dict]] = {}
    groups = run_groups(suite.runs(), stack_seeds)
    bar = tqdm(groups, desc=f"reproduce {suite.name}", unit="job", disable=not progress)
    for plan, method, seeds in bar:
        bar.set_postfix_str(f"{plan.slug} {method} seed {', '.join(map(str, seeds))}")
        waiting = tuple(
            s for s in seeds if not (run_path(plan, method, s, out) / EVAL_NAME).exists()
        )
        if waiting:
            train(plan, method, waiting, out, suite.variant(method), device)
        scores = evaluations.setdefault((plan.env_id, method), {})
        for seed in seeds:
            scores[seed] = evaluate(plan, method, seed, out, device, suite.shifts, suite.severities)
    return evaluations


def _train_seconds(suite: Suite, out: Path) -> float:
    """The training time of the suite's runs under ``out``, from each run's ``timing.json``."""
    from mcgd_agent.training.trainer import TIMING_NAME

    paths = [run_path(plan, method, seed, out) / TIMING_NAME for plan, method, seed in suite.runs()]
    seconds = [json.loads(path.read_text())["train_seconds"] for path in paths if path.is_file()]
    return float(sum(seconds))
