"""Run directories: the checkpoint file, its atomic writing and reading, and dataset fingerprints.

A run directory holds ``config.json`` (the flat config and the algorithm), ``checkpoint.pt``
(everything to resume and to act: see :func:`checkpoint_payload` in :mod:`mcgd_agent.trainer`)
and ``progress.jsonl``. The checkpoint names the dataset by the SHA-256 of its file, so a resume
on another dataset is refused.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import torch

from data_tools.atomic import write_atomically

CHECKPOINT_NAME = "checkpoint.pt"
CHECKPOINT_FORMAT = "mcgd-agent-checkpoint"
CHECKPOINT_VERSION = 1


def file_fingerprint(path: str | os.PathLike) -> str:
    """The SHA-256 of a file's bytes, as 64 hex digits."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def save_checkpoint(directory: str | os.PathLike, payload: dict[str, Any]) -> Path:
    """Writes ``payload`` to ``directory/checkpoint.pt`` atomically (a crash leaves the old one).

    Returns:
        the path written.
    """
    stamped = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **payload}
    return write_atomically(
        Path(directory) / CHECKPOINT_NAME, lambda temporary: torch.save(stamped, temporary)
    )


def load_checkpoint(directory: str | os.PathLike) -> dict[str, Any]:
    """The checkpoint of a run directory.

    Raises:
        FileNotFoundError: the directory or its checkpoint does not exist.
        ValueError: the file is not an MCGD agent checkpoint of a supported version.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise FileNotFoundError(
            f"run directory '{directory}' does not exist; pass the --out directory of 'mcgd train'."
        )
    path = directory / CHECKPOINT_NAME
    if not path.is_file():
        raise FileNotFoundError(
            f"'{directory}' holds no {CHECKPOINT_NAME}; train into it with "
            f"'mcgd train --dataset FILE --out {directory}'."
        )
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # torch raises several types for unreadable files
        raise ValueError(f"'{path}' is not a readable checkpoint ({error}).") from None
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"'{path}' is not an MCGD agent checkpoint.")
    if payload.get("version") != CHECKPOINT_VERSION:
        raise ValueError(
            f"'{path}' has checkpoint version {payload.get('version')}; this package reads "
            f"version {CHECKPOINT_VERSION}. Retrain with this version."
        )
    return payload
