"""``mcgd reproduce``: its options, mounted on the ``mcgd`` command, and the files it writes;
the work is :func:`mcgd_agent.experiments.reproduce.run_suite`.

Beside the report (``--report``), ``--out`` holds ``results.json`` (or ``--json``),
``marl-eval.json``, every episode's return in MARL-eval's layout
(:mod:`mcgd_agent.experiments.marl_eval`), and where the suite grades severities, each task's
robustness curves in ``<task>/robustness.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from data_tools.common.option_types import (
    add_overwrite_option,
    non_negative_float,
    output_dir,
    output_file,
    positive_int,
)
from mcgd_agent.base.device import DEVICES
from mcgd_agent.commands.exit_codes import Terminated, stop_outcome
from mcgd_agent.experiments.marl_eval import marl_eval_layout
from mcgd_agent.experiments.report import failure_text, format_report
from mcgd_agent.experiments.reproduce import run_suite
from mcgd_agent.experiments.suite_jobs import robustness_pictures
from mcgd_agent.experiments.suites import SUITES, load_suite
from mcgd_envs.package_version import install_line

MARL_EVAL_NAME = "marl-eval.json"
"""The suite's per-episode returns in MARL-eval's layout, beside ``results.json`` in ``--out``
(:mod:`mcgd_agent.experiments.marl_eval`)."""


def _reproduce(args: argparse.Namespace) -> int:
    from data_tools.common.atomic import write_atomically

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        results = run_suite(
            args.suite,
            out,
            not args.no_progress,
            args.workers,
            args.ray_address,
            args.device,
            args.gpus_per_run,
            args.stack_seeds,
        )
    except KeyboardInterrupt as stop:
        stopped, code = stop_outcome(isinstance(stop, Terminated))
        print(
            f"mcgd reproduce: {stopped}; what finished is kept in '{out}'. Run the same "
            "command again to continue.",
            file=sys.stderr,
        )
        return code
    command = f"mcgd reproduce --suite {args.suite_name}"
    report = format_report(results, command)
    json_text = json.dumps(results, indent=2) + "\n"
    json_path = Path(args.json) if args.json else out / "results.json"
    updates_out = args.overwrite or not args.json  # OUT/results.json follows every run
    write_atomically(
        json_path, lambda temporary: Path(temporary).write_text(json_text), overwrite=updates_out
    )
    marl_eval_text = json.dumps(marl_eval_layout(results), indent=1) + "\n"
    write_atomically(
        out / MARL_EVAL_NAME, lambda temporary: Path(temporary).write_text(marl_eval_text)
    )
    report_path = Path(args.report)
    write_atomically(
        report_path, lambda temporary: Path(temporary).write_text(report), overwrite=args.overwrite
    )
    pictures = robustness_pictures(results, out)
    print(report)
    print(
        f"mcgd reproduce: report in '{report_path}', raw results in '{json_path}', every "
        f"episode's return in MARL-eval's layout in '{out / MARL_EVAL_NAME}'."
    )
    for picture in pictures:
        print(f"mcgd reproduce: robustness curves in '{picture}'.")
    for error in results["errors"]:
        print(f"mcgd reproduce: failed: {failure_text(error)}", file=sys.stderr)
    return 1 if results["errors"] else 0


class _SuiteArgument(argparse.Action):
    """``--suite``: a suite's name or a JSON file (:func:`load_suite`), checked as parsed."""

    def __call__(self, parser, namespace, value, option_string=None) -> None:
        try:
            suite = SUITES[value] if value in SUITES else load_suite(Path(value))
        except (ValueError, OSError) as error:
            parser.error(str(error))
        namespace.suite, namespace.suite_name = suite, value


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Mounts ``mcgd reproduce``."""
    parser = subparsers.add_parser(
        "reproduce",
        help="methods x tasks x shifts from generated datasets, written to docs/results.md",
    )
    parser.add_argument(
        "--suite",
        action=_SuiteArgument,
        default=SUITES["quick"],
        help=f"{', '.join(SUITES)} or a JSON file of a suite (docs/agent.md); default quick",
    )
    parser.add_argument(
        "--out",
        default="mcgd-reproduce",
        type=output_dir,
        help="folder for datasets, runs and evaluations",
    )
    parser.add_argument(
        "--report", default="docs/results.md", type=output_file, help="the Markdown report"
    )
    parser.add_argument(
        "--json", type=output_file, help="the results as JSON (default: OUT/results.json)"
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=positive_int,
        default=1,
        help="1 (default): one job after another in this process; N: a local Ray with N CPUs "
        f"({install_line('ray')})",
    )
    where.add_argument(
        "--ray-address",
        help="join a running Ray cluster ('auto', or the address 'ray start --head' printed)",
    )
    parser.add_argument(
        "--device",
        choices=DEVICES,
        default="cpu",
        help="where training runs and trained policies act (auto: CUDA where it exists)",
    )
    parser.add_argument(
        "--gpus-per-run",
        type=non_negative_float,
        default=0.0,
        help="on Ray, the share of a GPU each training run and evaluation asks for (e.g. 0.25 "
        "with --device cuda puts four runs on a GPU)",
    )
    parser.add_argument(
        "--stack-seeds",
        action="store_true",
        help="train the seeds of each method and task as one stack of networks in one job "
        "(one Ray task): each seed's run is its run alone up to float rounding (see "
        "docs/research/training-step-cost.md for what it gains on a CPU and a GPU)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_overwrite_option(parser, "report", "json")
    parser.set_defaults(handler=_reproduce, suite_name="quick")
