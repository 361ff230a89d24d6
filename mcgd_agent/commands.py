"""``mcgd train`` and ``mcgd eval``: the agent package's subcommands.

Config precedence for ``mcgd train``: the defaults, then ``--config FILE`` (a flat JSON object
of config fields, e.g. a run's ``config.json``), then the options given on the command line.
``--resume`` continues the run in ``--out`` with its stored config; options may only raise
``--steps`` (anything else that differs is an error).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from data_tools.config_arguments import add_config_arguments, config_from_arguments
from mcgd_agent.algorithms import ALGORITHMS, algorithm
from mcgd_agent.config import TrainConfig, read_config_file, split_config

INTERRUPTED_EXIT_CODE = 130


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Mounts ``mcgd train`` and ``mcgd eval`` on the ``mcgd`` command."""
    train = subparsers.add_parser(
        "train", help="train an agent on an offline dataset (checkpoints, evaluation, resume)"
    )
    train.add_argument("--dataset", required=True, help="the .h5 dataset to learn from")
    train.add_argument("--algo", default="mcgd", choices=sorted(ALGORITHMS), help="algorithm")
    train.add_argument("--out", required=True, help="run directory (config, checkpoint, logs)")
    train.add_argument("--config", help="JSON file of config fields, e.g. a run's config.json")
    train.add_argument("--resume", action="store_true", help="continue the run in --out")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    added = {field.name for field in dataclasses.fields(TrainConfig)}
    add_config_arguments(train, TrainConfig)
    for entry in ALGORITHMS.values():
        add_config_arguments(train, entry.config_class, skip=tuple(added))
        added |= {field.name for field in dataclasses.fields(entry.config_class)}
    train.set_defaults(handler=_train)

    evaluate = subparsers.add_parser("eval", help="evaluate a trained policy over seeds")
    evaluate.add_argument("--policy", required=True, help="run directory of 'mcgd train'")
    evaluate.add_argument("--env", help="environment id (default: the one it was trained for)")
    evaluate.add_argument("--episodes", type=int, default=10, help="episodes per seed")
    evaluate.add_argument(
        "--seeds", nargs="+", default=["0"], help="seeds, e.g. '0 1 2' or '0,1,2' (default 0)"
    )
    evaluate.add_argument("--json", help="write the results to this JSON file")
    evaluate.add_argument(
        "--torch-threads", type=int, default=1, help="CPU threads of torch (default 1)"
    )
    evaluate.set_defaults(handler=_evaluate)


def _train(args: argparse.Namespace) -> int:
    from mcgd_agent.checkpoint import CHECKPOINT_NAME, load_checkpoint
    from mcgd_agent.trainer import Trainer

    entry = algorithm(args.algo)
    if args.resume:
        checkpoint = load_checkpoint(args.out)
        stored_train = TrainConfig(**checkpoint["train_config"])
        stored_algo = entry.config_class(**checkpoint["algo_config"])
        train_config, algo_config = _requested_configs(args, entry, stored_train, stored_algo)
        _check_resume_matches(
            (stored_train, stored_algo), (train_config, algo_config), checkpoint["algo"], args
        )
        trainer = Trainer.resume(args.dataset, args.out, steps=train_config.steps)
    else:
        if (Path(args.out) / CHECKPOINT_NAME).exists():
            raise ValueError(
                f"'{args.out}' already holds a run; continue it with --resume or choose "
                "another --out directory."
            )
        train_config, algo_config = _requested_configs(
            args, entry, TrainConfig(), entry.config_class()
        )
        trainer = Trainer(args.dataset, args.out, args.algo, train_config, algo_config)
    finished = trainer.train(progress=not args.no_progress)
    if not finished:
        print(
            f"mcgd train: interrupted at step {trainer.step}; checkpoint saved in '{args.out}'. "
            "Continue with --resume.",
            file=sys.stderr,
        )
        return INTERRUPTED_EXIT_CODE
    summary = f"mcgd train: {trainer.step} steps done; checkpoint in '{args.out}'"
    if trainer.last_evaluation is not None:
        evaluation = trainer.last_evaluation
        summary += (
            f"; last evaluation {evaluation['return_mean']:.2f} +- {evaluation['return_std']:.2f}"
        )
    print(summary + ".")
    return 0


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
    train_config = config_from_arguments(dataclasses.replace(base_train, **train_values), args)
    algo_config = config_from_arguments(dataclasses.replace(base_algo, **algo_values), args)
    return train_config, algo_config


def _check_resume_matches(
    stored: tuple[Any, Any], requested: tuple[Any, Any], stored_algo: str, args: Any
) -> None:
    if stored_algo != args.algo:
        raise ValueError(
            f"'{args.out}' holds a {stored_algo!r} run; resume it with --algo {stored_algo}."
        )
    differing = [
        f"{field.name} ({getattr(old, field.name)!r} -> {getattr(new, field.name)!r})"
        for old, new in zip(stored, requested)
        for field in dataclasses.fields(old)
        if field.name != "steps" and getattr(old, field.name) != getattr(new, field.name)
    ]
    if differing:
        raise ValueError(
            f"--resume continues '{args.out}' with its stored config, but these options differ: "
            f"{', '.join(differing)}. Drop them (only --steps may change) or train into a new "
            "--out directory."
        )


def _evaluate(args: argparse.Namespace) -> int:
    import torch

    from mcgd_agent.evaluation import evaluate_run

    if args.torch_threads < 1:
        raise ValueError(f"--torch-threads must be at least 1, got {args.torch_threads}.")
    torch.set_num_threads(args.torch_threads)
    seeds = _parse_seeds(args.seeds)
    results = evaluate_run(args.policy, env_id=args.env, episodes=args.episodes, seeds=seeds)
    print(
        f"{results['env']}: team return {results['mean']:.2f} +- {results['std']:.2f} "
        f"(mean +- std over {len(seeds)} seed(s), {args.episodes} episodes each)"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


def _parse_seeds(tokens: list[str]) -> list[int]:
    pieces = [piece for token in tokens for piece in token.split(",") if piece.strip()]
    try:
        return [int(piece) for piece in pieces]
    except ValueError:
        raise ValueError(
            f"--seeds takes integers, e.g. '--seeds 0 1 2' or '--seeds 0,1,2'; got {tokens}."
        ) from None
