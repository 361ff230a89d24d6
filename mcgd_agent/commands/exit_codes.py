"""The exit codes of the ``mcgd`` command (docs/errors.md), and the stop a SIGTERM asks for.

A SIGTERM (``kill``, a job scheduler, a container stopping) is handled like Ctrl-C: while a
command runs it raises :class:`Terminated`, a ``KeyboardInterrupt``, so every cleanup that
Ctrl-C gets (temporary files removed, finished files kept, a training checkpoint written) runs
for it too; the command then ends with :data:`TERMINATED_EXIT_CODE`.
"""

from __future__ import annotations

USER_ERROR_EXIT_CODE = 2
"""A user error: a bad option, a missing or unwritable file, a full disk (argparse's code)."""

POLICY_CODE_EXIT_CODE = 1
"""The user's own policy code raised an exception (its traceback is printed)."""

INTERRUPTED_EXIT_CODE = 130
"""Ctrl-C (128 + SIGINT, as shells report it); finished files are kept."""

TERMINATED_EXIT_CODE = 143
"""SIGTERM (128 + 15); finished files are kept, as for Ctrl-C."""


class Terminated(KeyboardInterrupt):
    """The process received SIGTERM (see the module docstring)."""


def raise_terminated(signum: int, frame: object) -> None:
    """A SIGTERM handler: raises :class:`Terminated` in the main thread."""
    raise Terminated


def stop_outcome(terminated: bool) -> tuple[str, int]:
    """What a command stopped by a signal says and returns: ``("terminated", 143)`` for a
    SIGTERM, ``("interrupted", 130)`` for Ctrl-C."""
    if terminated:
        return "terminated", TERMINATED_EXIT_CODE
    return "interrupted", INTERRUPTED_EXIT_CODE
