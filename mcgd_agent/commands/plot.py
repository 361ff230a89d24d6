"""``mcgd plot trajectories``, ``mcgd plot graph`` and ``mcgd plot curves``: pictures like the
paper's Figures 4 and 5, and learning curves.

- ``trajectories``: one MPE episode of a policy in the standard, attribute-shifted and dropout
  worlds, side by side (:func:`mcgd_envs.trajectory_plot.plot_shift_trajectories`). The policy is
  a run directory of ``mcgd train``, ``random``, ``module:factory``, or a shipped behaviour level
  of the task (``expert``, ``medium``), played without rollout noise.
- ``graph``: the coordination graph an MCGD run decided on at evenly spaced steps of one episode
  (:mod:`mcgd_agent.pictures.graph_plot`).
- ``curves``: the standard-world evaluations training runs logged, one line per method, seeds
  averaged (:mod:`mcgd_agent.pictures.learning_curves`).
- ``robustness``: several policies' robustness curves and scores side by side, from the JSON
  files of ``mcgd eval --severity`` (:mod:`mcgd_envs.robustness`).

An existing directory always counts as a run directory, even when its name is a level's. Torch
and matplotlib are imported only when a command runs, so ``mcgd`` starts fast.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from data_tools.common.option_types import (
    add_overwrite_option,
    image_file,
    input_file,
    non_negative_int,
    output_file,
    positive_int,
)
from mcgd_envs.evaluation import SHIFTS

MPE_TASKS = "mcgd/Spread-v0, mcgd/Tag-v0, mcgd/World-v0"


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Mounts ``mcgd plot trajectories``, ``graph`` and ``curves`` on the ``mcgd`` command."""
    plot = subparsers.add_parser(
        "plot", help="pictures: shifted trajectories, coordination graphs, learning curves"
    )
    commands = plot.add_subparsers(dest="plot_command", required=True)

    trajectories = commands.add_parser(
        "trajectories", help="one MPE episode in the standard, attribute and dropout worlds"
    )
    trajectories.add_argument(
        "--policy",
        required=True,
        help="a run directory of 'mcgd train', 'random', 'module:factory', or a shipped "
        "behaviour level of the task: 'expert' or 'medium' (noiseless)",
    )
    trajectories.set_defaults(handler=_trajectories)

    graph = commands.add_parser(
        "graph", help="the coordination graph an MCGD run used over the steps of one episode"
    )
    graph.add_argument("--policy", required=True, help="a run directory of 'mcgd train' (MCGD)")
    graph.add_argument("--shift", default="none", choices=SHIFTS, help="the world (default none)")
    graph.add_argument(
        "--panels",
        type=positive_int,
        default=6,
        help="evenly spaced steps of the episode drawn (6)",
    )
    graph.set_defaults(handler=_graph)

    curves = commands.add_parser(
        "curves", help="learning curves of training runs from their progress.jsonl"
    )
    curves.add_argument(
        "runs",
        nargs="+",
        help="run directories (trained with --eval-every); '<method>-seed<k>' folders of one "
        "method are averaged",
    )
    curves.add_argument("--title", default="", help="the picture's title")
    curves.add_argument(
        "--metric",
        default="return",
        help="'return' (the standard-world evaluations, the default) or a value the runs log "
        "every --log-every steps: a loss or a diagnostic such as q_mean, q_policy, q_gap "
        "(over-estimation), q_term, critic_grad_norm, policy_grad_norm",
    )
    curves.add_argument(
        "-o", "--out", required=True, type=image_file, help="the picture to write (.png)"
    )
    add_overwrite_option(curves, "out")
    curves.set_defaults(handler=_curves)

    robustness = commands.add_parser(
        "robustness",
        help="several policies' robustness curves side by side, from 'mcgd eval --severity "
        "--json' files",
    )
    robustness.add_argument(
        "results", nargs="+", type=input_file, help="JSON files of 'mcgd eval --severity'"
    )
    robustness.add_argument(
        "-o", "--out", required=True, type=image_file, help="the picture to write (.png)"
    )
    robustness.add_argument(
        "--markdown", type=output_file, help="also write the comparison report to this file"
    )
    add_overwrite_option(robustness, "out", "markdown")
    robustness.set_defaults(handler=_robustness)

    for command in (trajectories, graph):
        command.add_argument(
            "--env", help="environment id (default: a run directory's training env)"
        )
        command.add_argument(
            "--seed", type=non_negative_int, default=0, help="episode and policy seed (0)"
        )
        command.add_argument("--dropout-agent", help="the agent that drops out (default: drawn)")
        command.add_argument(
            "--dropout-step", type=non_negative_int, help="the step it drops out at (default: 0)"
        )
        command.add_argument(
            "-o", "--out", required=True, type=image_file, help="the picture to write (.png)"
        )
        add_overwrite_option(command, "out")


def _robustness(args: argparse.Namespace) -> int:
    from data_tools.common.atomic import write_atomically
    from mcgd_envs.robustness import format_robustness, plot_robustness, read_robustness

    by_policy = read_robustness(args.results)
    report = format_robustness(by_policy)
    write_atomically(
        args.out, lambda temporary: plot_robustness(by_policy, temporary), overwrite=args.overwrite
    )
    if args.markdown:
        write_atomically(
            args.markdown,
            lambda temporary: Path(temporary).write_text(report),
            overwrite=args.overwrite,
        )
    print(f"{report}\nmcgd plot: wrote {args.out}")
    return 0


def _trajectories(args: argparse.Namespace) -> int:
    from data_tools.common.atomic import write_atomically
    from mcgd_envs.trajectory_plot import plot_shift_trajectories

    act, env_id = _trajectory_policy(args.policy, args.env, args.seed)
    options = {"dropout": _dropout_options(args)}
    write_atomically(
        args.out,
        lambda temporary: plot_shift_trajectories(
            env_id, act, args.seed, temporary, policy_name=args.policy, shift_options=options
        ),
        overwrite=args.overwrite,
    )
    print(f"mcgd plot: wrote {args.out}")
    return 0


def _graph(args: argparse.Namespace) -> int:
    from data_tools.common.atomic import write_atomically
    from mcgd_agent.pictures.graph_plot import plot_graph_episode
    from mcgd_agent.pictures.graph_trace import record_graph_episode

    options = _dropout_options(args)
    if options and args.shift != "dropout":
        raise ValueError("--dropout-agent and --dropout-step apply to --shift dropout; add it.")
    policy, env_id = _mcgd_policy(args.policy, args.env)
    episode = record_graph_episode(policy, env_id, args.seed, args.shift, options)
    write_atomically(
        args.out,
        lambda temporary: plot_graph_episode(episode, temporary, args.panels, args.policy),
        overwrite=args.overwrite,
    )
    print(f"mcgd plot: wrote {args.out}")
    return 0


def _curves(args: argparse.Namespace) -> int:
    from data_tools.common.atomic import write_atomically
    from mcgd_agent.pictures.learning_curves import plot_curves, read_curves

    curves = read_curves(args.runs, args.metric)
    write_atomically(
        args.out,
        lambda temporary: plot_curves(curves, temporary, args.title, args.metric),
        overwrite=args.overwrite,
    )
    print(f"mcgd plot: wrote {args.out}")
    return 0


def _trajectory_policy(spec: str, env_id: str | None, seed: int) -> tuple[Any, str]:
    """``act(observations (B, N, obs_dim), states (B, S))`` of the policy ``spec`` names (reset
    to ``seed``), and the env id it plays."""
    from mcgd_agent.experiments.evaluation import resolve_agent_policy
    from mcgd_envs.policies import batched_act

    policy, env = resolve_agent_policy(spec, env_id)
    _require_mpe(env.env_id)
    policy.reset(seed=seed)
    return batched_act(policy, env, spec), env.env_id


def _require_mpe(env_id: str) -> None:
    from mcgd_envs.registry import spec

    if spec(env_id).family != "mpe":
        raise ValueError(
            f"trajectory pictures are drawn for MPE tasks ({MPE_TASKS}); {env_id} is not one. "
            "For other tasks draw the coordination graph with 'mcgd plot graph'."
        )


def _mcgd_policy(directory: str, env_id: str | None) -> tuple[Any, str]:
    """The MCGD policy of a run directory and the env id it plays (default: its training env)."""
    from mcgd_agent.base.checkpoint import load_checkpoint
    from mcgd_agent.experiments.evaluation import resolve_agent_policy

    algo = load_checkpoint(directory).get("algo")
    if algo != "mcgd":
        raise ValueError(
            f"'{directory}' holds a {algo!r} run; coordination graphs exist only for MCGD runs "
            "('mcgd train --algo mcgd'). Pass the run directory of an MCGD agent."
        )
    policy, env = resolve_agent_policy(directory, env_id)
    return policy, env.env_id


def _dropout_options(args: argparse.Namespace) -> dict[str, Any]:
    """The ``AgentDropout`` keyword arguments that ``--dropout-agent`` / ``--dropout-step``
    give."""
    options: dict[str, Any] = {}
    if args.dropout_agent is not None:
        options["agent"] = args.dropout_agent
    if args.dropout_step is not None:
        options["dropout_step"] = args.dropout_step
    return options
