"""Writing a file so that it is either the old one or the complete new one, never half.

A file is written to a temporary file beside its target (``.<stem>.tmp-<pid>-<n><suffix>``),
flushed to disk, then published onto the target:

* with ``overwrite``, by ``os.replace`` (a reader sees the old file or the new one);
* without, by ``os.link`` then removing the temporary name, so the check that the target does
  not exist holds at the moment of publication: of two writers racing for one path, the second
  gets :class:`TargetExistsError` and the first file stays as it was.

A full disk (or quota) while writing or flushing raises :class:`NoSpaceError` naming the
target; the temporary file is removed either way, so a failed write leaves nothing behind.

>>> write_atomically(run_dir / "notes.txt", lambda tmp: tmp.write_text("done"))  # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import errno
import itertools
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

NO_SPACE_ERRNOS: frozenset[int] = frozenset({errno.ENOSPC, errno.EDQUOT})
"""``errno`` values meaning the disk or the user's quota is full."""
_NO_HARD_LINKS_ERRNOS = frozenset({errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP})
"""``os.link`` failures of file systems without hard links (FAT, some network mounts)."""
_TEMPORARY_COUNTER = itertools.count()


class _OneLineOSError(OSError):
    """An ``OSError`` whose ``str`` is its whole message (no ``[Errno n]`` prefix)."""

    def __init__(self, code: int, path: str | os.PathLike, message: str) -> None:
        super().__init__(code, message, os.fspath(path))

    def __str__(self) -> str:
        return self.strerror


class NoSpaceError(_OneLineOSError):
    """The disk or quota filled up while writing ``filename`` (``errno.ENOSPC``); nothing of the
    write was left behind."""

    def __init__(self, path: str | os.PathLike) -> None:
        super().__init__(
            errno.ENOSPC,
            path,
            f"no space left on device writing '{os.fspath(path)}'; free space or write elsewhere.",
        )


class TargetExistsError(_OneLineOSError, FileExistsError):
    """``filename`` exists and the write was not asked to replace it (``errno.EEXIST``)."""

    def __init__(self, path: str | os.PathLike) -> None:
        super().__init__(
            errno.EEXIST,
            path,
            f"'{os.fspath(path)}' already exists; choose another path, or pass --overwrite to "
            "replace it.",
        )


def check_target(path: str | os.PathLike, *, overwrite: bool) -> None:
    """Refuses up front a write that :func:`publish` would refuse at its end.

    Raises:
        TargetExistsError: ``path`` exists and ``overwrite`` is false.
    """
    if not overwrite and os.path.lexists(path):
        raise TargetExistsError(path)


def temporary_path(path: str | os.PathLike) -> Path:
    """A name beside ``path``, unique to this process and call, with the same suffix."""
    path = Path(path)
    number = next(_TEMPORARY_COUNTER)
    return path.with_name(f".{path.stem}.tmp-{os.getpid()}-{number}{path.suffix}")


def is_no_space(error: BaseException) -> bool:
    """Whether ``error``, or an exception it was raised from or during, is a full disk or quota
    (torch, for one, raises a ``RuntimeError`` during the ``OSError`` of its file)."""
    seen: set[int] = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, OSError) and error.errno in NO_SPACE_ERRNOS:
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


@contextlib.contextmanager
def no_space_as_error(path: str | os.PathLike) -> Iterator[None]:
    """Turns a full disk inside the block (see :func:`is_no_space`) into :class:`NoSpaceError`
    naming ``path``; other exceptions pass unchanged."""
    try:
        yield
    except NoSpaceError:
        raise
    except Exception as error:
        if is_no_space(error):
            raise NoSpaceError(path) from error
        raise


def publish(temporary: str | os.PathLike, path: str | os.PathLike, *, overwrite: bool) -> Path:
    """Flushes the finished file ``temporary`` to disk and gives it the name ``path``.

    The temporary name is gone afterwards, whether this succeeds or raises.

    Raises:
        TargetExistsError: ``path`` exists (checked atomically) and ``overwrite`` is false.
        NoSpaceError: the disk filled up while flushing.
    """
    temporary, path = Path(temporary), Path(path)
    try:
        with no_space_as_error(path):
            _fsync(temporary)
        if overwrite:
            os.replace(temporary, path)
        else:
            _link_exclusively(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
    return path


def write_atomically(
    path: str | os.PathLike, write: Callable[[Path], Any], *, overwrite: bool = True
) -> Path:
    """Calls ``write(temporary)`` on a file beside ``path`` (same suffix), then publishes it onto
    ``path`` (see :func:`publish`); if ``write`` fails or is interrupted, the temporary file is
    removed.

    Example: ``write_atomically(run_dir / "notes.txt", lambda tmp: tmp.write_text("done"))``.

    Raises:
        TargetExistsError: ``path`` exists, before or after ``write``, and ``overwrite`` is
            false.
        NoSpaceError: the disk filled up while writing or flushing.
    """
    check_target(path, overwrite=overwrite)
    temporary = temporary_path(path)
    try:
        with no_space_as_error(path):
            write(temporary)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return publish(temporary, path, overwrite=overwrite)


def torch_save_to(obj: Any) -> Callable[[Path], None]:
    """A ``write`` for :func:`write_atomically` that ``torch.save``-s ``obj``.

    Torch writes through a Python file here, so a full disk surfaces as :class:`NoSpaceError`
    (``torch.save`` to a path raises a bare ``RuntimeError`` instead).
    Example: ``write_atomically(run_dir / "ckpt.pt", torch_save_to(state))``.
    """
    import torch

    def save(temporary: Path) -> None:
        with open(temporary, "wb") as handle:
            torch.save(obj, handle)

    return save


def _link_exclusively(temporary: Path, path: Path) -> None:
    """Gives ``temporary`` the second name ``path`` unless ``path`` exists, atomically; where
    the file system has no hard links, claims ``path`` with an exclusive create first (an empty
    file is visible at ``path`` until the rename then)."""
    try:
        os.link(temporary, path)
        return
    except FileExistsError:
        raise TargetExistsError(path) from None
    except OSError as error:
        if error.errno not in _NO_HARD_LINKS_ERRNOS:
            raise
    try:
        os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        raise TargetExistsError(path) from None
    try:
        os.replace(temporary, path)
    except BaseException:
        path.unlink(missing_ok=True)  # the empty file claiming the name is ours
        raise


def _fsync(path: Path) -> None:
    with open(path, "rb") as handle:
        os.fsync(handle.fileno())
