"""``mcgd data train-behavior`` and ``mcgd data export-behavior``."""

from __future__ import annotations

import argparse
from pathlib import Path

from data_tools.behavior.config import MATD3Config
from data_tools.common.config_arguments import (
    add_config_arguments,
    check_field_types,
    config_from_arguments,
    read_config_file,
)
from data_tools.common.option_types import (
    input_dir,
    input_file,
    non_negative_int,
    output_dir,
    positive_int,
)
from mcgd_envs import spec

# The handlers import the trainer (and torch) only when they run, so `mcgd` starts fast.

CHECKPOINT = "checkpoint.pt"
"""The file of a train-behavior run directory that ``--resume`` continues from."""


def _train(args: argparse.Namespace) -> int:
    from data_tools.behavior.trainer import BehaviorTrainer

    base = _config_file(Path(args.config)) if args.config else MATD3Config()
    config = config_from_arguments(base, args, env_id=args.env_id)
    spec(config.env_id)  # an unknown id is an error before the run directory is made
    has_run = (Path(args.out) / CHECKPOINT).exists()
    if args.resume and not has_run:
        raise ValueError(
            f"--resume: '{args.out}' holds no {CHECKPOINT}; drop --resume to start a run there."
        )
    if has_run and not args.resume:
        raise ValueError(
            f"'{args.out}' already holds a run; continue it with --resume or choose another --out."
        )
    trainer = BehaviorTrainer(config, Path(args.out))
    if args.resume:
        trainer.resume()
    trainer.train(progress=not args.quiet)
    print(f"trained {config.env_id} for {trainer.step} steps into {args.out}")
    return 0


def _config_file(path: Path) -> MATD3Config:
    """The :class:`MATD3Config` in the JSON file ``path``, its values' types checked first.

    Raises:
        ValueError: the file is no JSON object, or a value has the wrong type.
    """
    check_field_types(read_config_file(path), f"config file '{path}'", MATD3Config)
    return MATD3Config.load(path)


def _export(args: argparse.Namespace) -> int:
    from data_tools.behavior.levels import export_levels

    if not (Path(args.run) / "config.json").is_file():
        raise ValueError(
            f"'{args.run}' is not a train-behavior run (it has no config.json); pass the --out "
            "folder of 'mcgd data train-behavior'."
        )
    destination = Path(args.to) if args.to else None
    folder = export_levels(
        Path(args.run),
        destination,
        args.episodes,
        args.env,
        args.rescore,
        overwrite=args.overwrite,
        replace_shipped=args.replace_shipped,
    )
    print(f"exported behaviour levels to {folder}")
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Adds the behaviour-policy subcommands to the ``mcgd data`` subparsers."""
    train = subparsers.add_parser("train-behavior", help="train MATD3 behaviour policies")
    train.add_argument("env_id", help="environment id, e.g. mcgd/Spread-v0")
    train.add_argument("--out", required=True, type=output_dir, help="run directory (created)")
    train.add_argument("--config", type=input_file, help="JSON MATD3Config to start from")
    train.add_argument("--resume", action="store_true", help="continue from --out's checkpoint")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    add_config_arguments(train, MATD3Config, skip=("env_id",))
    train.set_defaults(handler=_train)

    export = subparsers.add_parser(
        "export-behavior", help="choose quality levels from a run's snapshots and ship them"
    )
    export.add_argument("run", type=input_dir, help="run directory written by train-behavior")
    where = export.add_mutually_exclusive_group(required=True)
    where.add_argument("--to", type=output_dir, help="destination folder")
    where.add_argument(
        "--replace-shipped",
        action="store_true",
        help="replace the package's shipped policies of the task (a source checkout installed "
        "with 'pip install -e .' only); every later generate of the task uses them",
    )
    export.add_argument(
        "--overwrite", action="store_true", help="replace the levels the --to folder holds"
    )
    export.add_argument(
        "--episodes",
        type=positive_int,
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
        type=non_negative_int,
        default=0,
        metavar="EPISODES",
        help="score every snapshot afresh over EPISODES episodes with the levels' rollout noise "
        "(0.1 MPE, 0.2 MuJoCo) and choose by these returns instead of the logged evaluations "
        "(default 0: the logged ones)",
    )
    export.set_defaults(handler=_export)
