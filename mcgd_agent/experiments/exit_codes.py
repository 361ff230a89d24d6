"""The exit codes of the ``mcgd`` command (docs/errors.md)."""

from __future__ import annotations

USER_ERROR_EXIT_CODE = 2
"""A user error: a bad option, a missing or unwritable file, a full disk (argparse's code)."""

POLICY_CODE_EXIT_CODE = 1
"""The user's own policy code raised an exception (its traceback is printed)."""

INTERRUPTED_EXIT_CODE = 130
"""Ctrl-C (128 + SIGINT, as shells report it); finished files are kept."""
