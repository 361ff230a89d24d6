"""Writing a file so that it is either the old one or the complete new one, never half."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path


def write_atomically(path: str | os.PathLike, write: Callable[[Path], object]) -> Path:
    """Calls ``write(temporary)`` on a file beside ``path`` (same suffix), then renames it onto
    ``path``; if ``write`` fails or is interrupted, the temporary file is removed.
    Example: ``write_atomically(run_dir / "ckpt.pt", lambda tmp: torch.save(state, tmp))``.
    """
    path = Path(path)
    temporary = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        write(temporary)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    os.replace(temporary, path)
    return path
