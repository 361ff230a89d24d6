"""``mcgd reproduce``: methods x tasks x shifts, several seeds, from datasets it generates, into a
Markdown report (``docs/results.md``).

For every task of a suite the command generates the dataset (the shipped behaviour level, seed
0), trains every method on it once per seed (``mcgd train`` with that seed), and scores each
trained policy with :func:`mcgd_envs.evaluation.evaluate_under_shifts` in the standard, the
attribute-shifted and the dropout worlds (evaluation seed = training seed). A cell of the report
is the mean and standard deviation over the training seeds of the per-seed mean team return.

Everything lands in ``--out``: ``<task>/<quality>.h5``, ``<task>/<method>-seed<s>/`` (the run
directory) and, beside each run, ``shift-eval.json``. A rerun skips what is finished (a
dataset on disk, a run at its last step, an evaluation on disk), so an interrupted suite
continues where it stopped.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from data_tools.option_types import output_dir, output_file
from mcgd_agent.experiments.exit_codes import INTERRUPTED_EXIT_CODE
from mcgd_agent.experiments.report import combine_seeds, format_report
from mcgd_agent.experiments.suites import SHORT_RUN_CONFIGS, SUITES, Suite, TaskPlan
from mcgd_envs.package_version import package_version

EVAL_NAME = "shift-eval.json"


def run_suite(suite: Suite, out: Path, progress: bool = True) -> dict[str, Any]:
    """Generates, trains and evaluates everything of ``suite`` under ``out``.

    Returns:
        ``{"suite", "package_version", "date", "seconds", "tasks": {env_id: {"plan", "dataset",
        "reference_returns", "methods": {method: {shift: summary}}}}}``, each summary the
        :func:`mcgd_envs.evaluation.summarize` of the per-seed scores (plus ``"normalized"``).
    """
    from data_tools.generate import reference_returns

    started = time.perf_counter()
    jobs = [
        (plan, method, seed)
        for plan in suite.tasks
        for method in suite.methods
        for seed in suite.seeds
    ]
    datasets = {plan.env_id: _dataset(plan, out, progress) for plan in suite.tasks}
    evaluations: dict[tuple[str, str], list[dict]] = {}
    bar = tqdm(jobs, desc=f"reproduce {suite.name}", unit="run", disable=not progress)
    for plan, method, seed in bar:
        bar.set_postfix_str(f"{plan.slug} {method} seed {seed}")
        run_dir = out / plan.slug / f"{method}-seed{seed}"
        _train(plan, method, seed, datasets[plan.env_id], run_dir)
        evaluation = _evaluate(plan, method, seed, run_dir)
        evaluations.setdefault((plan.env_id, method), []).append(evaluation)
    tasks = {}
    for plan in suite.tasks:
        tasks[plan.env_id] = {
            "plan": dataclasses.asdict(plan),
            "dataset": os.fspath(datasets[plan.env_id]),
            "reference_returns": list(reference_returns(plan.env_id)),
            "methods": {
                method: combine_seeds(evaluations[(plan.env_id, method)])
                for method in suite.methods
            },
        }
    return {
        "suite": suite.name,
        "seeds": list(suite.seeds),
        "package_version": package_version(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
        "cpu_count": os.cpu_count(),
        "seconds": time.perf_counter() - started,
        "tasks": tasks,
    }


def _dataset(plan: TaskPlan, out: Path, progress: bool) -> Path:
    from data_tools.generate import generate

    path = out / plan.slug / f"{plan.quality}.h5"
    if path.exists():  # written atomically: a file here is complete
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    return generate(plan.env_id, plan.quality, plan.dataset_episodes, 0, path, progress=progress)


def _train(plan: TaskPlan, method: str, seed: int, dataset: Path, run_dir: Path) -> None:
    from mcgd_agent.base.checkpoint import CHECKPOINT_NAME
    from mcgd_agent.training.algorithms import algorithm
    from mcgd_agent.training.config import TrainConfig
    from mcgd_agent.training.trainer import Trainer

    if (run_dir / CHECKPOINT_NAME).exists():
        trainer = Trainer.resume(dataset, run_dir)
    else:
        train_config = TrainConfig(
            steps=plan.train_steps, seed=seed, eval_every=0, checkpoint_every=plan.train_steps
        )
        algo_config = algorithm(method).config_class(**SHORT_RUN_CONFIGS.get(method, {}))
        trainer = Trainer(dataset, run_dir, method, train_config, algo_config)
    if trainer.step < plan.train_steps and not trainer.train(progress=False):
        raise KeyboardInterrupt


def _evaluate(plan: TaskPlan, method: str, seed: int, run_dir: Path) -> dict[str, Any]:
    from data_tools.atomic import write_atomically
    from mcgd_agent.experiments.evaluation import known_reference_returns
    from mcgd_agent.training.algorithms import load_policy
    from mcgd_envs.evaluation import evaluate_under_shifts

    path = run_dir / EVAL_NAME
    if path.exists():
        return json.loads(path.read_text())
    results = evaluate_under_shifts(
        plan.env_id,
        load_policy(run_dir, seed=seed),
        episodes=plan.eval_episodes,
        seeds=(seed,),
        reference_returns=known_reference_returns(plan.env_id),
        policy_name=f"{method} ({run_dir})",
    )
    text = json.dumps(results, indent=2) + "\n"
    write_atomically(path, lambda temporary: Path(temporary).write_text(text))
    return results


def _reproduce(args: argparse.Namespace) -> int:
    from data_tools.atomic import write_atomically

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        results = run_suite(SUITES[args.suite], out, progress=not args.no_progress)
    except KeyboardInterrupt:
        print(
            f"mcgd reproduce: interrupted; what finished is kept in '{out}'. Run the same "
            "command again to continue.",
            file=sys.stderr,
        )
        return INTERRUPTED_EXIT_CODE
    command = f"mcgd reproduce --suite {args.suite}"
    report = format_report(results, command)
    json_text = json.dumps(results, indent=2) + "\n"
    write_atomically(out / "results.json", lambda temporary: Path(temporary).write_text(json_text))
    report_path = Path(args.report)
    write_atomically(report_path, lambda temporary: Path(temporary).write_text(report))
    print(report)
    print(f"mcgd reproduce: report in '{report_path}', raw results in '{out / 'results.json'}'.")
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Mounts ``mcgd reproduce``."""
    parser = subparsers.add_parser(
        "reproduce",
        help="methods x tasks x shifts from generated datasets, written to docs/results.md",
    )
    parser.add_argument("--suite", choices=sorted(SUITES), default="quick", help="what to run")
    parser.add_argument(
        "--out",
        default="mcgd-reproduce",
        type=output_dir,
        help="folder for datasets, runs and evaluations",
    )
    parser.add_argument(
        "--report", default="docs/results.md", type=output_file, help="the Markdown report"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(handler=_reproduce)
