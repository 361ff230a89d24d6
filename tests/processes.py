"""Commands a test starts and must not leave behind: :func:`running` starts one in a session of
its own and kills what is left of that session however the test ends (a failed assertion or a
timeout included), so a stuck child cannot slow the tests after it."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
from collections.abc import Iterator, Sequence


@contextlib.contextmanager
def running(command: Sequence[str], **options) -> Iterator[subprocess.Popen]:
    """``subprocess.Popen(command, **options)`` in a new session, killed on leaving the block."""
    process = subprocess.Popen(list(command), start_new_session=True, **options)
    try:
        yield process
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()
