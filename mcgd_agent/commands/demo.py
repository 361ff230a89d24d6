"""``mcgd demo``: its options, mounted on the ``mcgd`` command; the work is
:func:`mcgd_agent.experiments.demo.run_demo`."""

from __future__ import annotations

import argparse
from pathlib import Path

from data_tools.common.option_types import non_negative_int, output_dir, positive_int


def _demo(args: argparse.Namespace) -> int:
    from mcgd_agent.experiments.demo import run_demo

    print(run_demo(Path(args.out), args.episodes, args.steps, args.eval_episodes, args.seed))
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Mounts ``mcgd demo``."""
    demo = subparsers.add_parser(
        "demo", help="dataset, MCGD and BC training, evaluation under shifts on Spread, in minutes"
    )
    demo.add_argument(
        "--out", default="mcgd-demo", type=output_dir, help="folder for the dataset, run, picture"
    )
    demo.add_argument("--episodes", type=positive_int, default=400, help="episodes in the dataset")
    demo.add_argument(
        "--steps", type=positive_int, default=500, help="training steps of MCGD and of BC"
    )
    demo.add_argument(
        "--eval-episodes", type=positive_int, default=20, help="episodes per seed and shift"
    )
    demo.add_argument("--seed", type=non_negative_int, default=0, help="seed of every stage")
    demo.set_defaults(handler=_demo)
