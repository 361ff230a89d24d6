"""The ``mcgd`` command. Each package owns its subcommands; this module only mounts them."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from data_tools import commands as data_commands
from mcgd_agent import commands as agent_commands
from mcgd_agent import demo, plot_commands, reproduce
from mcgd_envs import commands as env_commands


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mcgd", description="Robust offline multi-agent RL: environments, data, agents."
    )
    subparsers = parser.add_subparsers(dest="command", required=True)
    env_commands.add_commands(subparsers)
    data_commands.add_commands(subparsers)
    agent_commands.add_commands(subparsers)
    demo.add_commands(subparsers)
    reproduce.add_commands(subparsers)
    plot_commands.add_commands(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except (ValueError, FileNotFoundError) as error:
        print(f"mcgd {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
