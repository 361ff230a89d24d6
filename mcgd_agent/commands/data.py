"""``mcgd data``: inspecting, validating, importing and exporting dataset files.

Paths and counts are checked as the options are parsed (:mod:`data_tools.common.option_types`); bad
data raises a :class:`~data_tools.file_format.errors.DatasetError` (a ``ValueError``). The ``mcgd``
entry point prints either as one line with exit code 2.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from data_tools.common.option_types import (
    finite_float,
    input_dir,
    json_object,
    non_negative_int,
    output_file,
    positive_int,
)
from data_tools.exchange.omar import import_omar
from data_tools.file_format.schema import QUALITIES
from data_tools.loading.card import dataset_card
from data_tools.loading.dataset import load
from data_tools.loading.validation import validate
from mcgd_agent.commands import behavior as behavior_commands


def _info(args: argparse.Namespace) -> int:
    with load(args.file, in_memory=False, env_id=args.env) as dataset:
        print(dataset_card(dataset))
    return 0


def _validate(args: argparse.Namespace) -> int:
    report = validate(args.file, env_id=args.env)
    print(f"OK {report.path}: {report.summary()}")
    return 0


def _import_omar(args: argparse.Namespace) -> int:
    path = import_omar(
        args.directory,
        args.output,
        env_id=args.env,
        quality=args.quality,
        episode_length=args.episode_length,
        agents=args.agents.split(",") if args.agents else None,
        ref_returns=(args.ref_random, args.ref_expert),
        overwrite=args.overwrite,
    )
    print(f"OK {path}: {validate(path).summary()}")
    return 0


def _generate(args: argparse.Namespace) -> int:
    from data_tools.generation.generate import generate

    path = generate(
        args.env_id,
        args.quality,
        args.episodes,
        args.seed,
        Path(args.output),
        shift=args.shift,
        shift_options=args.shift_options,
        num_envs=args.num_envs,
        progress=not args.quiet,
        overwrite=args.overwrite,
    )
    print(dataset_card(load(path)))
    return 0


def _export(args: argparse.Namespace) -> int:
    from data_tools.exchange.minari_export import export_minari

    folder = export_minari(
        args.file,
        args.dataset_id,
        overwrite=args.overwrite,
        author=args.author,
        code_permalink=args.code_permalink,
    )
    print(f"OK {args.dataset_id}: Minari dataset in '{folder}'")
    return 0


def _list(args: argparse.Namespace) -> int:
    from data_tools.behavior.catalogue import shipped_levels
    from data_tools.behavior.levels import levels_of
    from mcgd_envs import registered_ids, spec

    for env_id in registered_ids():
        if spec(env_id).kwargs:
            continue
        try:
            shipped = shipped_levels(env_id)
        except FileNotFoundError:
            print(f"{env_id}: random only (no behaviour policies shipped)")
            continue
        levels = []
        for level in levels_of(env_id):
            entry = shipped["levels"].get(level)
            if level == "random":
                levels.append(f"random ({shipped['random_return']:.1f})")
            elif entry is not None and "eval_return" in entry:
                levels.append(f"{level} ({entry['eval_return']:.1f})")
            elif entry is not None:
                levels.append(f"{level} ({len(entry['files'])} snapshots)")
        print(f"{env_id}: " + ", ".join(levels))
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Mounts ``mcgd data`` and its subcommands on the ``mcgd`` command."""
    data = subparsers.add_parser("data", help="offline datasets: inspect, validate, import")
    commands = data.add_subparsers(dest="data_command", required=True)

    info = commands.add_parser("info", help="print a dataset card")
    info.add_argument("file", help="dataset file (.h5)")  # load() names a missing file
    info.add_argument("--env", help="fail unless the file holds this environment id")
    info.set_defaults(handler=_info)

    check = commands.add_parser("validate", help="check every part of a dataset file")
    check.add_argument("file", help="dataset file (.h5)")  # load() names a missing file
    check.add_argument("--env", help="fail unless the file holds this environment id")
    check.set_defaults(handler=_validate)

    omar = commands.add_parser("import-omar", help="convert an OMAR dataset folder")
    omar.add_argument(
        "directory", type=input_dir, help="folder with obs_i/acs_i/rews_i/next_obs_i/dones_i.npy"
    )
    omar.add_argument(
        "-o", "--output", required=True, type=output_file, help="dataset file to write (.h5)"
    )
    omar.add_argument("--env", required=True, help="environment id, e.g. mcgd/Spread-v0")
    omar.add_argument("--quality", required=True, choices=QUALITIES, help="data quality")
    omar.add_argument(
        "--episode-length", type=positive_int, default=25, help="steps per episode (default 25)"
    )
    omar.add_argument("--agents", help="comma-separated agent names (default agent_0,...)")
    omar.add_argument(
        "--ref-random", type=finite_float, default=math.nan, help="random policy's team return"
    )
    omar.add_argument(
        "--ref-expert", type=finite_float, default=math.nan, help="expert policy's team return"
    )
    omar.add_argument("--overwrite", action="store_true", help="replace an existing output")
    omar.set_defaults(handler=_import_omar)

    generate = commands.add_parser("generate", help="roll out a behaviour level into a file")
    generate.add_argument("env_id", help="base environment id, e.g. mcgd/Spread-v0")
    generate.add_argument("--quality", required=True, help="level; 'mcgd data list' shows them")
    generate.add_argument("--episodes", type=positive_int, required=True, help="episodes to record")
    generate.add_argument(
        "--seed", type=non_negative_int, default=0, help="episode e is reset with seed + e"
    )
    generate.add_argument(
        "-o", "--output", required=True, type=output_file, help="dataset file to write (.h5)"
    )
    generate.add_argument("--shift", choices=["attribute", "dropout"], help="record shifted data")
    generate.add_argument(
        "--shift-options",
        type=json_object,
        help="JSON object of the shift's options, recorded in the file, e.g. '{\"severity\": 2}' "
        "(docs/shifts.md); needs --shift",
    )
    generate.add_argument(
        "--num-envs", type=positive_int, default=256, help="worlds stepped together"
    )
    generate.add_argument("--overwrite", action="store_true", help="replace an existing output")
    generate.add_argument("--quiet", action="store_true", help="no progress bar")
    generate.set_defaults(handler=_generate)

    export = commands.add_parser("export", help="write a dataset file in another library's format")
    export.add_argument("file", help="dataset file (.h5)")  # load() names a missing file
    export.add_argument(
        "--format", required=True, choices=["minari"], help="minari: a local Minari dataset"
    )
    export.add_argument(
        "--dataset-id", required=True, help="Minari dataset id, e.g. mcgd/spread-expert-v0"
    )
    export.add_argument(
        "--author", help="the Minari dataset's author (default: the package that wrote the file)"
    )
    export.add_argument(
        "--code-permalink",
        help="the Minari dataset's code_permalink: where the code that made the data lives "
        "(default: the package's Source URL, where its metadata names one)",
    )
    export.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    export.set_defaults(handler=_export)

    listing = commands.add_parser("list", help="quality levels available per task")
    listing.set_defaults(handler=_list)

    behavior_commands.add_commands(commands)
