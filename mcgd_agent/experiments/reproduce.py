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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from data_tools.option_types import output_dir, output_file
from mcgd_agent.experiments.exit_codes import INTERRUPTED_EXIT_CODE
from mcgd_envs.evaluation import SHIFTS, summarize
from mcgd_envs.package_version import PACKAGE, package_version

EVAL_NAME = "shift-eval.json"


@dataclass(frozen=True)
class TaskPlan:
    """One task of a suite.

    Attributes:
        env_id: the environment.
        quality: the behaviour level the dataset is generated from.
        dataset_episodes: episodes in the dataset.
        train_steps: gradient steps of every method.
        eval_episodes: evaluation episodes per seed and shift.
    """

    env_id: str
    quality: str
    dataset_episodes: int
    train_steps: int
    eval_episodes: int

    @property
    def slug(self) -> str:
        """``"spread"`` for ``"mcgd/Spread-v0"``: the task's folder name."""
        return self.env_id.split("/")[-1].removesuffix("-v0").lower()


@dataclass(frozen=True)
class Suite:
    """Tasks, methods and seeds of one reproduction.

    Attributes:
        name: ``"quick"`` or ``"full"``.
        tasks: the tasks, in report order.
        methods: algorithm names of :data:`mcgd_agent.training.algorithms.ALGORITHMS`, MCGD first.
        seeds: training (and evaluation) seeds.
    """

    name: str
    tasks: tuple[TaskPlan, ...]
    methods: tuple[str, ...]
    seeds: tuple[int, ...]


METHODS = ("mcgd", "diffusion-ql", "omar", "matd3bc", "bc")

SUITES = {
    "quick": Suite(
        "quick",
        (
            TaskPlan("mcgd/Spread-v0", "expert", 1000, 2000, 20),
            TaskPlan("mcgd/HalfCheetah-2x3-v0", "good", 20, 2000, 3),
        ),
        METHODS,
        (0, 1),
    ),
    "full": Suite(
        "full",
        (
            TaskPlan("mcgd/Spread-v0", "expert", 4000, 20_000, 50),
            TaskPlan("mcgd/Tag-v0", "expert", 4000, 20_000, 50),
            TaskPlan("mcgd/World-v0", "expert", 4000, 20_000, 50),
            TaskPlan("mcgd/HalfCheetah-2x3-v0", "good", 100, 20_000, 10),
            TaskPlan("mcgd/Ant-2x4-v0", "good", 100, 20_000, 10),
            TaskPlan("mcgd/Ant-4x2-v0", "good", 100, 20_000, 10),
        ),
        METHODS,
        (0, 1, 2, 3, 4),
    ),
}
"""The quick suite finishes within an hour on 2 cores; the full one covers the six tasks."""

SHORT_RUN_CONFIGS: dict[str, dict[str, Any]] = {
    "mcgd": {"denoiser_lr": 1e-3, "critic_lr": 1e-3},
}
"""Config fields changed from the defaults for runs of thousands rather than 10^5 steps (the
paper's 2e-4 learning rate needs far more steps than a suite can afford on a CPU)."""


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


def combine_seeds(evaluations: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """One summary per shift over training seeds, from each seed's one-seed evaluation.

    Args:
        evaluations: :func:`evaluate_under_shifts` results, each for one seed.

    Returns:
        ``{shift: {"mean", "std", "per_seed"}}`` (``"normalized"`` too where the evaluations
        have it).
    """
    combined = {}
    for shift in SHIFTS:
        summary = summarize([value for entry in evaluations for value in entry[shift]["per_seed"]])
        if "normalized" in evaluations[0][shift]:
            summary["normalized"] = summarize(
                [value for entry in evaluations for value in entry[shift]["normalized"]["per_seed"]]
            )
        combined[shift] = summary
    return combined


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


def format_report(results: Mapping[str, Any], command: str) -> str:
    """The Markdown report of :func:`run_suite`'s ``results``, made by ``command``."""
    lines = [
        "# Results",
        "",
        f"Made by `{command}` with {PACKAGE} {results['package_version']} on {results['date']}, "
        f"{results['cpu_count']} CPU cores, in {results['seconds'] / 60:.0f} minutes. Each cell is "
        f"the mean ± std over training seeds {results['seeds']} of the mean team return of the "
        "evaluation episodes (evaluation seed = training seed); the normalised score "
        "`100 * (return - random) / (behaviour - random)`, where the task's reference returns are "
        "known, follows in brackets.",
        "",
        "Every method runs with its default config (`mcgd train --help`), except "
        + "; ".join(
            f"{method}: " + ", ".join(f"`{name}` {value}" for name, value in fields.items())
            for method, fields in SHORT_RUN_CONFIGS.items()
        )
        + " (runs this short need larger learning rates than the paper's 2e-4).",
        "",
    ]
    for env_id, task in results["tasks"].items():
        plan = task["plan"]
        lines += [
            f"## {env_id}",
            "",
            f"Dataset: {plan['dataset_episodes']} episodes of the `{plan['quality']}` behaviour "
            f"level (`{Path(task['dataset']).name}`); {plan['train_steps']} training steps per "
            f"method; {plan['eval_episodes']} evaluation episodes per seed and shift.",
            "",
            "| method | " + " | ".join(SHIFTS) + " |",
            "|---|" + "---:|" * len(SHIFTS),
        ]
        for method, by_shift in task["methods"].items():
            cells = [_cell(by_shift[shift]) for shift in SHIFTS]
            lines.append(f"| {method} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Where MCGD does and does not beat the baselines", ""]
    lines += comparison_lines(results)
    return "\n".join(lines) + "\n"


def comparison_lines(results: Mapping[str, Any]) -> list[str]:
    """One line per task and shift comparing MCGD with the best baseline and with Diffusion-QL
    (the diffusion policy without a coordination graph), then a count of the wins."""
    lines, wins, cells = [], 0, 0
    for env_id, task in results["tasks"].items():
        methods = task["methods"]
        if "mcgd" not in methods or len(methods) < 2:
            continue
        for shift in SHIFTS:
            ours = methods["mcgd"][shift]["mean"]
            baselines = {name: m[shift]["mean"] for name, m in methods.items() if name != "mcgd"}
            best = max(baselines, key=baselines.get)
            verdict = "beats" if ours > baselines[best] else "does not beat"
            wins += ours > baselines[best]
            cells += 1
            line = (
                f"- {env_id}, {shift}: MCGD {ours:.1f} {verdict} the best baseline, {best} "
                f"{baselines[best]:.1f} ({_relative(ours, baselines[best])})"
            )
            if "diffusion-ql" in baselines and best != "diffusion-ql":
                line += (
                    f"; Diffusion-QL {baselines['diffusion-ql']:.1f} "
                    f"({_relative(ours, baselines['diffusion-ql'])})"
                )
            lines.append(line + ".")
    if cells:
        lines += [
            "",
            f"MCGD is ahead of every baseline in {wins} of {cells} task-shift cells. The paper "
            "reports +5.7 % over the best diffusion baseline on standard MPE data and up to "
            "+14.2 % under agent dropout, from far longer training than these runs; a difference "
            "smaller than the standard deviations above is not a result either way.",
        ]
    return lines


def _relative(ours: float, theirs: float) -> str:
    """``ours`` relative to ``theirs``: ``"+3.2 %"``."""
    if theirs == 0:
        return f"{ours - theirs:+.1f}"
    return f"{100 * (ours - theirs) / abs(theirs):+.1f} %"


def _cell(summary: Mapping[str, Any]) -> str:
    cell = f"{summary['mean']:.1f} ± {summary['std']:.1f}"
    if "normalized" in summary:
        cell += f" [{summary['normalized']['mean']:.0f}]"
    return cell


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
