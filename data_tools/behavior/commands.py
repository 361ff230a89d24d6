"""``mcgd data train-behavior`` and ``mcgd data export-behavior``."""

from __future__ import annotations

import argparse
from pathlib import Path

from data_tools.behavior.config import MATD3Config
from data_tools.config_arguments import add_config_arguments, config_from_arguments

# The handlers import the trainer (and torch) only when they run, so `mcgd` starts fast.


def _train(args: argparse.Namespace) -> int:
    from data_tools.behavior.trainer import BehaviorTrainer

    base = MATD3Config.load(args.config) if args.config else MATD3Config()
    config = config_from_arguments(base, args, env_id=args.env_id)
    trainer = BehaviorTrainer(config, Path(args.out))
    if args.resume and (Path(args.out) / "checkpoint.pt").exists():
        trainer.resume()
    trainer.train(progress=not args.quiet)
    print(f"trained {config.env_id} for {trainer.step} steps into {args.out}")
    return 0


def _export(args: argparse.Namespace) -> int:
    from data_tools.behavior.levels import export_levels

    destination = Path(args.to) if args.to else None
    folder = export_levels(Path(args.run), destination, args.episodes, args.env, args.rescore)
    print(f"exported behaviour levels to {folder}")
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Adds the behaviour-policy subcommands to the ``mcgd data`` subparsers."""
    train = subparsers.add_parser("train-behavior", help="train MATD3 behaviour policies")
    train.add_argument("env_id", help="environment id, e.g. mcgd/Spread-v0")
    train.add_argument("--out", required=True, help="run directory (created)")
    train.add_argument("--config", help="JSON MATD3Config to start from")
    train.add_argument("--resume", action="store_true", help="continue from --out's checkpoint")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    add_config_arguments(train, MATD3Config, skip=("env_id",))
    train.set_defaults(handler=_train)

    export = subparsers.add_parser(
        "export-behavior", help="choose quality levels from a run's snapshots and ship them"
    )
    export.add_argument("run", help="run directory written by train-behavior")
    export.add_argument("--to", help="destination folder (default: the package's policies)")
    export.add_argument(
        "--episodes",
        type=int,
        default=50,
        help="episodes of random actions for the random reference return",
    )
    export.add_argument(
        "--env",
        help="the task the levels are for (default: the run's); a centralised run also serves "
        "another partition of its robot, e.g. mcgd/Ant-4x2-v0 from an Ant 2x4 run",
    )
    export.add_argument(
        "--rescore",
        type=int,
        default=0,
        metavar="EPISODES",
        help="score every snapshot afresh over EPISODES episodes with the levels' rollout noise "
        "(0.1 MPE, 0.2 MuJoCo) and choose by these returns instead of the logged evaluations "
        "(default 0: the logged ones)",
    )
    export.set_defaults(handler=_export)
