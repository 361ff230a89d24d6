"""The ``mcgd`` command. Each package owns its subcommands; this module only mounts them and
turns what goes wrong into what the user reads (docs/errors.md):

- a user error (a bad option, a missing or unwritable file, a full disk, sizes that do not fit
  in memory): one line
  ``mcgd <command>: error: <what is wrong and what to do>``, exit code 2;
- Ctrl-C, also during imports and start-up: one line, exit code 130; SIGTERM likewise, exit
  code 143;
- an exception raised by the user's own policy code: the traceback of that code, then one line,
  exit code 1;
- anything else is a bug of the suite and keeps its whole traceback.

An error line may quote text from a file (a name, a field); its control characters are escaped
(:func:`data_tools.common.terminal_text.printable`).
"""

from __future__ import annotations

import argparse
import errno
import re
import signal
import sys
import threading
from collections.abc import Sequence
from typing import NoReturn

from data_tools.common.option_types import check_new_outputs
from data_tools.common.terminal_text import printable
from mcgd_agent.commands.exit_codes import (
    POLICY_CODE_EXIT_CODE,
    USER_ERROR_EXIT_CODE,
    Terminated,
    raise_terminated,
    stop_outcome,
)

USER_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EROFS, errno.EEXIST})
"""``OSError`` numbers that are the user's to fix (full disk or quota, permissions, a read-only
file system, an output that exists), printed as one line."""


class OptionError(ValueError):
    """A bad command line, as ``argparse`` found it.

    Attributes:
        command: ``"mcgd <command>"``, the command whose options are wrong.
    """

    def __init__(self, command: str, message: str) -> None:
        super().__init__(message)
        self.command = command


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are :class:`OptionError`, printed as one line like
    every other user error (no usage block). A message of an option type
    (:mod:`data_tools.common.option_types`) names its option where it says ``{option}``."""

    def error(self, message: str) -> NoReturn:
        match = re.fullmatch(r"argument (\S+): (.*)", message, re.DOTALL)
        if match and "{option}" in match[2]:
            option = max(match[1].split("/"), key=len)  # '-o/--out' -> '--out'
            message = match[2].replace("{option}", option)
        raise OptionError(" ".join(self.prog.split()[:2]), message)


def build_parser() -> argparse.ArgumentParser:
    """The ``mcgd`` parser with every package's subcommands."""
    from mcgd_agent.commands import data as data_commands
    from mcgd_agent.commands import demo, reproduce
    from mcgd_agent.commands import envs as env_commands
    from mcgd_agent.commands import plot as plot_commands
    from mcgd_agent.commands import train_eval as agent_commands
    from mcgd_envs.package_version import PACKAGE, package_version

    parser = OneLineParser(
        prog="mcgd", description="Robust offline multi-agent RL: environments, data, agents."
    )
    parser.add_argument("--version", action="version", version=f"{PACKAGE} {package_version()}")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for package in (env_commands, data_commands, agent_commands, demo, reproduce, plot_commands):
        package.add_commands(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs ``mcgd`` with ``argv`` (default: the command line); returns the exit code."""
    command = "mcgd"
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, raise_terminated) if in_main_thread else None
    try:
        args = build_parser().parse_args(argv)
        command = f"mcgd {args.command}"
        check_new_outputs(args)
        return args.handler(args)
    except OptionError as error:
        return _report(error.command, error)
    except KeyboardInterrupt as stop:
        stopped, code = stop_outcome(isinstance(stop, Terminated))
        print(f"{command}: {stopped}; finished files are kept.", file=sys.stderr)
        return code
    except Exception as error:
        return _report(command, error)
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


def _report(command: str, error: Exception) -> int:
    """Prints a user's error as one line, or a policy's as its traceback and one line, and
    returns the exit code; re-raises anything else (a bug keeps its traceback)."""
    from mcgd_envs.policies import PolicyCodeError

    if isinstance(error, PolicyCodeError):
        print(f"{error.user_traceback}{command}: error: {error}", file=sys.stderr)
        return POLICY_CODE_EXIT_CODE
    if isinstance(error, MemoryError):
        error = f"out of memory ({error}); lower the sizes asked for (e.g. --batch-size)."
    elif isinstance(error, OSError):
        if not isinstance(error, FileNotFoundError) and error.errno not in USER_ERRNOS:
            raise error
        if str(error).startswith("[Errno"):  # the OS's own wording: say which file
            error = f"'{error.filename}': {error.strerror}; check the path and its permissions."
    elif not isinstance(error, ValueError):
        raise error
    print(f"{command}: error: {printable(str(error))}", file=sys.stderr)
    return USER_ERROR_EXIT_CODE


if __name__ == "__main__":
    sys.exit(main())
