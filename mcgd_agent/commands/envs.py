"""``mcgd envs``: the environment package's subcommands."""

from __future__ import annotations

import argparse

from mcgd_envs.registry import make_parallel, registered_ids, spec


def _describe(env_id: str) -> str:
    env = make_parallel(env_id)
    agents = list(env.possible_agents)
    observation = env.observation_space(agents[0])
    action = env.action_space(agents[0])
    env.close()
    return (
        f"{env_id}\n    {spec(env_id).description}\n"
        f"    agents: {', '.join(agents)}\n"
        f"    per agent: observation {observation.shape} {observation.dtype}, "
        f"action Box({action.low.min():g}, {action.high.max():g}, {action.shape}, {action.dtype})"
    )


def _list_envs(args: argparse.Namespace) -> int:
    ids = [env_id for env_id in registered_ids() if args.family in (None, spec(env_id).family)]
    for env_id in ids:
        print(_describe(env_id))
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Mounts ``mcgd envs`` on the ``mcgd`` command."""
    envs = subparsers.add_parser("envs", help="list every registered environment id")
    envs.add_argument("--family", choices=["mpe", "mamujoco"], help="only this family")
    envs.set_defaults(handler=_list_envs)
