"""``mcgd train`` and ``mcgd eval``: the agent package's subcommands.

Config precedence for ``mcgd train``: the defaults, then ``--config FILE`` (a flat JSON object
of config fields, e.g. a run's ``config.json``), then the options given on the command line.
``--resume`` continues the run in ``--out`` with its stored config; options may only raise
``--steps`` (anything else that differs is an error). An option that the chosen ``--algo`` does
not read is an error, as is a config-file value of the wrong type.

``--device`` (both commands) is not part of the config: a run may resume on another device, and
``cuda`` on a machine without CUDA is refused before anything is read.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import signal
import sys
from pathlib import Path
from typing import Any

from data_tools.common.config_arguments import (
    add_config_arguments,
    check_field_types,
    config_from_arguments,
    read_config_file,
)
from data_tools.common.option_types import (
    add_overwrite_option,
    image_file,
    input_file,
    json_object,
    output_dir,
    output_file,
    positive_int,
    severity_list,
    thread_count,
)
from mcgd_agent.commands.exit_codes import stop_outcome
from mcgd_agent.training.algorithms import ALGORITHMS, algorithm
from mcgd_agent.training.config import TrainConfig, split_config
from mcgd_envs.evaluation import MAX_EPISODES, SHIFTS

MAX_STACKED_SEEDS = 64
"""The most seeds ``mcgd train --seeds`` stacks in one process."""

DATA_DEFAULTS_NOTE = (
    "A default 'on <kind> data' is the algorithm's authors' setting for that kind of data, "
    "picked by the environment family and quality the dataset records: OMAR's code "
    "(ling-pan/OMAR, main.py) on mpe data and per MaMuJoCo dataset, Diffusion-QL's "
    "(Zhendong-Wang/Diffusion-Policies-for-Offline-RL, main.py) gradient norm per dataset; "
    "the suite's 'good' level takes their expert settings. MCGD's q_weight on imperfect data "
    "(every level below expert and good) is the suite's own rule, chosen by the sweep "
    "docs/sweeps/q-weight-by-quality-mcgd.json on standard-world returns "
    "(docs/research/imperfect-data.md). An option or --config sets any field, and each run's "
    "config.json records what it used (docs/agent.md, section 11)."
)
"""The epilog of ``mcgd train --help``: where the per-data defaults come from."""


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Mounts ``mcgd train`` and ``mcgd eval`` on the ``mcgd`` command."""
    train = subparsers.add_parser(
        "train",
        help="train an agent on an offline dataset (checkpoints, evaluation, resume)",
        epilog=DATA_DEFAULTS_NOTE,
    )
    train.add_argument(
        "--dataset", required=True, type=input_file, help="the .h5 dataset to learn from"
    )
    train.add_argument("--algo", default="mcgd", choices=sorted(ALGORITHMS), help="algorithm")
    train.add_argument(
        "--out", required=True, type=output_dir, help="run directory (config, checkpoint, logs)"
    )
    train.add_argument(
        "--config", type=input_file, help="JSON file of config fields, e.g. a run's config.json"
    )
    train.add_argument("--resume", action="store_true", help="continue the run in --out")
    train.add_argument(
        "--seeds",
        help="train these seeds as one stack of networks in one process (ranges and lists, "
        "e.g. '0-4'): each seed's run goes to OUT/seed-<seed> and loads, evaluates and resumes "
        "like a run of that seed alone; instead of --seed",
    )
    _add_device_argument(
        train,
        "where to train: cpu (the default; the same numbers for the same seed as ever), cuda "
        "(the dataset moves to the GPU once, batches are drawn there), or auto (cuda if "
        "available, else cpu); a resumed run may change it",
    )
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    added = {field.name for field in dataclasses.fields(TrainConfig)}
    add_config_arguments(train, TrainConfig)
    notes = _algorithm_default_notes()
    for entry in ALGORITHMS.values():
        add_config_arguments(train, entry.config_class, skip=tuple(added), default_notes=notes)
        added |= {field.name for field in dataclasses.fields(entry.config_class)}
    train.set_defaults(handler=_train)

    evaluate = subparsers.add_parser(
        "eval", help="score a policy under the shifts over seeds (table, JSON, Markdown, plot)"
    )
    evaluate.add_argument(
        "--policy",
        required=True,
        help="a run directory of 'mcgd train', 'random', a shipped behaviour level of the task "
        "('expert', 'medium'; MuJoCo 'good', 'medium', 'poor'; played without rollout noise), "
        "or 'module:factory' (see docs/evaluate-your-policy.md)",
    )
    evaluate.add_argument(
        "--env", help="environment id (required unless --policy is a run directory)"
    )
    evaluate.add_argument(
        "--shift", default=",".join(SHIFTS), help=f"comma list (default {','.join(SHIFTS)})"
    )
    evaluate.add_argument(
        "--severity",
        type=severity_list,
        default=None,
        help="comma list of severities, e.g. 0,0.25,0.5,0.75,1,1.5: score each shift of "
        "--shift along them (0: the standard world, 1: the shifted world) and print its "
        "robustness curve and score (docs/shifts.md)",
    )
    evaluate.add_argument(
        "--shift-options",
        type=shift_options_json,
        default=None,
        help='JSON object: per shift, its options, e.g. \'{"dropout": {"unit": "agent"}}\' '
        "drops whole MuJoCo agents instead of one joint (docs/shifts.md)",
    )
    evaluate.add_argument(
        "--acting",
        type=acting_json,
        default=None,
        help="JSON object of fields of how a trained agent acts, replacing its run's, e.g. "
        '\'{"node_update": "ddpm", "candidate_selection": "final"}\' for MCGD\'s sampler or '
        "'{\"action_samples\": 10}' for Diffusion-QL",
    )
    evaluate.add_argument(
        "--episodes", type=positive_int, default=100, help="episodes per seed and shift"
    )
    evaluate.add_argument(
        "--seeds", default="0-4", help="ranges and lists, e.g. '0-4' or '0,2,5' (default 0-4)"
    )
    evaluate.add_argument("--json", type=output_file, help="write the results to this JSON file")
    evaluate.add_argument(
        "--markdown", type=output_file, help="write a Markdown report to this file"
    )
    evaluate.add_argument(
        "--plot",
        type=image_file,
        help="write a bar chart (with --severity: the curves) to this image file (e.g. scores.png)",
    )
    add_overwrite_option(evaluate, "json", "markdown", "plot")
    evaluate.add_argument(
        "--torch-threads", type=thread_count, default=1, help="CPU threads of torch (default 1)"
    )
    evaluate.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_device_argument(
        evaluate,
        "where a trained agent (a run directory) computes its actions: cpu (default), cuda, or "
        "auto (cuda if available); other policies ignore it",
    )
    evaluate.set_defaults(handler=_evaluate)


def _add_device_argument(parser: argparse.ArgumentParser, help_text: str) -> None:
    from mcgd_agent.base.device import DEVICES

    parser.add_argument("--device", default="cpu", choices=DEVICES, help=help_text)


def _algorithm_default_notes() -> dict[str, str]:
    """Per algorithm option, which algorithms read it and their defaults:
    ``"omar; default: 1.0"``, or ``"default: 50 (mcgd), 5 (diffusion-ql)"`` where they differ,
    then the defaults an algorithm takes on one kind of data
    (``"; omar on mpe data: 0.01"``, ``"; omar on mamujoco/medium data: 0.7"``)."""
    defaults: dict[str, dict[str, Any]] = {}
    for name, entry in ALGORITHMS.items():
        for field in dataclasses.fields(entry.config_class):
            defaults.setdefault(field.name, {})[name] = field.default
    notes = {}
    for field_name, by_algo in defaults.items():
        values = set(map(repr, by_algo.values()))
        if len(values) > 1:
            notes[field_name] = "default: " + ", ".join(
                f"{value} ({algo})" for algo, value in by_algo.items()
            )
        else:
            notes[field_name] = f"{', '.join(by_algo)}; default: {next(iter(by_algo.values()))}"
        notes[field_name] += "".join(
            f"; {algo} on {kind} data: {defaults[field_name]!r}"
            for algo in by_algo
            for kind, defaults in ALGORITHMS[algo].data_defaults.items()
            if field_name in defaults
        )
    return notes


def _train(args: argparse.Namespace) -> int:
    from mcgd_agent.base.device import resolve_device
    from mcgd_agent.training.seed_stack_trainer import SeedStackTrainer

    device = resolve_device(args.device)
    _check_algorithm_options(args)
    if args.seeds is None:
        run = _trainer(args, Path(args.out), device)
        runs = [run]
    else:
        if args.seed is not None:
            raise ValueError("--seed trains one seed and --seeds several; give one of them.")
        seeds = parse_seeds(
            args.seeds, MAX_STACKED_SEEDS, "a stack holds every seed's networks, so"
        )
        runs = [_trainer(args, Path(args.out) / f"seed-{seed}", device, seed) for seed in seeds]
        run = runs[0] if len(runs) == 1 else SeedStackTrainer(runs)
    finished = run.train(progress=not args.no_progress)
    places = ", ".join(f"'{trainer.run_dir}'" for trainer in runs)
    if not finished:
        stopped, code = stop_outcome(run.stop_signal == signal.SIGTERM)
        print(
            f"mcgd train: {stopped} at step {run.step}; checkpoint saved in {places}. "
            "Continue with --resume.",
            file=sys.stderr,
        )
        return code
    summary = f"mcgd train: {run.step} steps done; checkpoint in {places}"
    evaluations = [trainer.last_evaluation for trainer in runs if trainer.last_evaluation]
    if evaluations:
        described = "; ".join(
            f"{evaluation['return_mean']:.2f} +- {evaluation['return_std']:.2f}"
            for evaluation in evaluations
        )
        summary += f"; last evaluation {described}"
    print(summary + ".")
    return 0


def _trainer(args: argparse.Namespace, run_dir: Path, device: Any, seed: int | None = None) -> Any:
    """The trainer of ``run_dir``: resumed from its checkpoint with ``--resume``, else new
    (with ``seed`` in place of the configs' where given)."""
    from mcgd_agent.base.checkpoint import (
        CHECKPOINT_NAME,
        load_checkpoint,
        rebuilding_from,
        stored_config,
    )
    from mcgd_agent.training.trainer import Trainer

    entry = algorithm(args.algo)
    if args.resume:
        checkpoint = load_checkpoint(run_dir)
        with rebuilding_from(run_dir):
            stored = checkpoint["algo"]
            if stored != args.algo:
                raise ValueError(
                    f"'{run_dir}' holds a {stored!r} run; resume it with --algo {stored}, "
                    f"or train --algo {args.algo} into a new --out."
                )
            stored_train = TrainConfig(**checkpoint["train_config"])
            stored_algo = stored_config(entry.config_class, checkpoint["algo_config"])
        train_config, algo_config = _requested_configs(args, entry, stored_train, stored_algo)
        _check_resume_matches((stored_train, stored_algo), (train_config, algo_config), run_dir)
        return Trainer.resume(args.dataset, run_dir, train_config.steps, device, checkpoint)
    if (run_dir / CHECKPOINT_NAME).exists():
        raise ValueError(
            f"'{run_dir}' already holds a run; continue it with --resume or choose "
            "another --out directory."
        )
    train_config, algo_config = _requested_configs(
        args, entry, TrainConfig(), entry.default_config(*_dataset_kind(args.dataset))
    )
    if seed is not None:
        train_config = dataclasses.replace(train_config, seed=seed)
    return Trainer(args.dataset, run_dir, args.algo, train_config, algo_config, device=device)


def _dataset_kind(path: str) -> tuple[str, str]:
    """The environment id the dataset at ``path`` was recorded in and its quality (its arrays
    are not read)."""
    import data_tools

    with data_tools.load(path, in_memory=False) as dataset:
        return dataset.env_id, dataset.quality


def _requested_configs(
    args: argparse.Namespace, entry: Any, base_train: TrainConfig, base_algo: Any
) -> tuple[TrainConfig, Any]:
    """``base_*`` with the ``--config`` file's fields, then the command-line options."""
    file_values = read_config_file(args.config) if args.config else {}
    file_algo = file_values.pop("algo", args.algo)
    if file_algo != args.algo:
        raise ValueError(
            f"config file '{args.config}' is for algorithm {file_algo!r}, not {args.algo!r}; "
            f"pass --algo {file_algo} or another file."
        )
    train_values, algo_values = split_config(file_values, TrainConfig, entry.config_class)
    check_field_types(file_values, f"config file '{args.config}'", TrainConfig, entry.config_class)
    train_config = config_from_arguments(dataclasses.replace(base_train, **train_values), args)
    algo_config = config_from_arguments(dataclasses.replace(base_algo, **algo_values), args)
    return train_config, algo_config


def _check_algorithm_options(args: argparse.Namespace) -> None:
    """Raises ``ValueError`` naming every algorithm option on the command line that
    ``--algo`` does not read, and the algorithms that read it."""
    own = {field.name for field in dataclasses.fields(TrainConfig)}
    own |= {field.name for field in dataclasses.fields(algorithm(args.algo).config_class)}
    readers: dict[str, list[str]] = {}
    for name, entry in ALGORITHMS.items():
        for field in dataclasses.fields(entry.config_class):
            if field.name not in own and getattr(args, field.name, None) is not None:
                readers.setdefault(field.name, []).append(name)
    if readers:
        unread = "; ".join(
            f"--{option.replace('_', '-')} (read by {', '.join(algos)})"
            for option, algos in readers.items()
        )
        raise ValueError(
            f"--algo {args.algo} does not read {unread}; drop the option or choose an "
            "algorithm that reads it."
        )


def _check_resume_matches(
    stored: tuple[Any, Any], requested: tuple[Any, Any], run_dir: Path
) -> None:
    differing = [
        f"{field.name} ({getattr(old, field.name)!r} -> {getattr(new, field.name)!r})"
        for old, new in zip(stored, requested)
        for field in dataclasses.fields(old)
        if field.name != "steps" and getattr(old, field.name) != getattr(new, field.name)
    ]
    if differing:
        raise ValueError(
            f"--resume continues '{run_dir}' with its stored config, but these options differ: "
            f"{', '.join(differing)}. Drop them (only --steps may change) or train into a new "
            "--out directory."
        )


def _evaluate(args: argparse.Namespace) -> int:
    seeds = parse_seeds(args.seeds, limit=MAX_EPISODES // args.episodes)
    shifts = [shift.strip() for shift in args.shift.split(",") if shift.strip()]
    if args.severity is not None:
        shifts = [shift for shift in shifts if shift != "none"]  # severity 0 is the standard

    import torch

    from mcgd_agent.base.device import resolve_device
    from mcgd_agent.experiments.evaluation import evaluate_policy, write_reports
    from mcgd_envs.evaluation import describe_scores, format_table
    from mcgd_envs.robustness import format_robustness

    device = resolve_device(args.device)
    torch.set_num_threads(args.torch_threads)
    results = evaluate_policy(
        args.policy,
        args.env,
        shifts,
        args.episodes,
        seeds,
        progress=not args.no_progress,
        shift_options=args.shift_options,
        device=device,
        acting=args.acting,
        severities=args.severity,
    )
    metadata = results["metadata"]
    if args.severity is not None:
        print(format_robustness({metadata["policy"]: results}), end="")
    else:
        table = format_table(metadata["env_id"], {metadata["policy"]: results})
        print(f"{table}\n\n{describe_scores(metadata)}")
    write_reports(results, args.json, args.markdown, args.plot, overwrite=args.overwrite)
    return 0


def shift_options_json(text: str) -> dict[str, dict[str, Any]]:
    """``--shift-options``: a JSON object of shift name -> object of that shift's options."""
    return json_object(
        text,
        "--shift-options",
        "shift -> object of options",
        '{"dropout": {"unit": "agent"}}',
        lambda value: all(isinstance(options, dict) for options in value.values()),
    )


def acting_json(text: str) -> dict[str, Any]:
    """``--acting``: a JSON object of config field -> value."""
    return json_object(text, "--acting", "field -> value", '{"num_candidates": 10}')


def parse_seeds(text: str, limit: int = MAX_EPISODES, limit_reason: str | None = None) -> list[int]:
    """``"0-4"`` -> ``[0, 1, 2, 3, 4]``, ``"0,2"`` -> ``[0, 2]``; ranges and lists mix
    (``"0-2,7"``). The seeds are counted before they are listed, so ``"0-100000000"`` is
    refused at once.

    Args:
        limit, limit_reason: the most seeds allowed and why (default: an evaluation's
            episodes).

    Raises:
        ValueError: a token that is neither a non-negative int nor a range ``LOW-HIGH`` with
            ``LOW <= HIGH``, more than ``limit`` seeds, or a seed named twice.
    """
    ranges = []
    for token in text.split(","):
        match = re.fullmatch(r"(\d+)(?:-(\d+))?", token.strip())
        low, high = (int(match[1]), int(match[2] or match[1])) if match else (0, -1)
        if high < low:
            raise ValueError(
                f"--seeds {text!r}: {token.strip()!r} is not a seed or a range; give "
                "non-negative integers and ranges LOW-HIGH, e.g. '--seeds 0-4' or '--seeds 0,2,5'."
            )
        ranges.append((low, high))
    count = sum(high - low + 1 for low, high in ranges)
    if count > limit:
        reason = limit_reason or (
            f"an evaluation plays at most {MAX_EPISODES} episodes, so with these --episodes"
        )
        raise ValueError(
            f"--seeds {text!r} names {count} seeds; {reason} give at most {limit} seeds."
        )
    seeds = [seed for low, high in ranges for seed in range(low, high + 1)]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds {text!r} names a seed twice; give each seed once.")
    return seeds
