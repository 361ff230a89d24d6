"""SHA-256 digests of the files this suite writes, recorded when written and checked when read.

A file written with :func:`write_with_digest` gets a sidecar ``<name>.sha256.json`` beside it:

    {"file": "checkpoint.pt", "sha256": "<64 hex>", "previous_sha256": "<64 hex> or null"}

The sidecar is published just before the file, listing the file's new digest and the one it
replaces, so whichever of the two is on disk after a crash between the two renames matches.
:func:`read_verified` refuses a file that matches neither (a flipped bit, a truncated copy) with
:class:`DigestMismatchError`; a file without a sidecar (written before digests were recorded)
is read unchecked.

>>> write_with_digest(run / "checkpoint.pt", torch_save_to(state))  # doctest: +SKIP
>>> data = read_verified(run / "checkpoint.pt", fix="retrain it")  # doctest: +SKIP
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

from data_tools.common.atomic import write_atomically

DIGEST_SUFFIX = ".sha256.json"
"""Appended to a file's name to name its sidecar."""


class DigestMismatchError(ValueError):
    """A file's bytes do not match the SHA-256 recorded for it.

    Attributes:
        path: the file.
    """

    def __init__(self, path: str | os.PathLike, recorded_in: str, fix: str) -> None:
        self.path = os.fspath(path)
        super().__init__(
            f"'{self.path}' does not match the SHA-256 recorded in {recorded_in} (it was damaged "
            f"or changed after it was written); {fix}"
        )


def sha256_hex(data: bytes) -> str:
    """The SHA-256 of ``data``, as 64 hex digits."""
    return hashlib.sha256(data).hexdigest()


def file_sha256(path: str | os.PathLike) -> str:
    """The SHA-256 of a file's bytes, as 64 hex digits (read in blocks of 1 MiB)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def digest_path(path: str | os.PathLike) -> Path:
    """The sidecar of ``path``: ``checkpoint.pt`` -> ``checkpoint.pt.sha256.json``."""
    path = Path(path)
    return path.with_name(path.name + DIGEST_SUFFIX)


def write_with_digest(path: str | os.PathLike, write: Callable[[Path], Any]) -> Path:
    """Writes ``path`` with :func:`~data_tools.common.atomic.write_atomically` (replacing it) and
    records its SHA-256 in its sidecar, published just before the file.

    Returns:
        ``path``.
    """
    path = Path(path)

    def write_and_record(temporary: Path) -> None:
        write(temporary)
        record = {
            "file": path.name,
            "sha256": file_sha256(temporary),
            "previous_sha256": file_sha256(path) if path.is_file() else None,
        }
        text = json.dumps(record, indent=2) + "\n"
        write_atomically(digest_path(path), lambda sidecar: sidecar.write_text(text))

    return write_atomically(path, write_and_record)


def read_verified(path: str | os.PathLike, fix: str) -> bytes:
    """The bytes of ``path``, checked against its sidecar if it has one.

    Args:
        path: the file.
        fix: what to do if the file does not match, e.g. ``"retrain into a new --out"``.

    Raises:
        FileNotFoundError: no file at ``path``.
        DigestMismatchError: the bytes match neither digest of the sidecar.
        ValueError: the sidecar is not a digest record.
    """
    sidecar = digest_path(path)
    if not sidecar.is_file():
        return Path(path).read_bytes()
    try:
        record = json.loads(sidecar.read_text())
        accepted = {record["sha256"], record["previous_sha256"]} - {None}
    except (ValueError, KeyError, TypeError):
        raise ValueError(
            f"'{sidecar}' is not a SHA-256 record of '{path}'; delete it to read the file "
            "unchecked, or write the file again."
        ) from None
    return verified_bytes(path, accepted, f"'{sidecar}'", fix)


def verified_bytes(
    path: str | os.PathLike, accepted: Collection[str], recorded_in: str, fix: str
) -> bytes:
    """The bytes of ``path`` if their SHA-256 is one of ``accepted``.

    Args:
        path: the file.
        accepted: hex digests the file may have.
        recorded_in: where they were recorded, for the message (e.g. ``"'levels.json'"``).
        fix: what to do if the file does not match.

    Raises:
        DigestMismatchError: the file's SHA-256 is not in ``accepted``.
    """
    data = Path(path).read_bytes()
    if sha256_hex(data) not in accepted:
        raise DigestMismatchError(path, recorded_in, fix)
    return data
