"""Run directories: the checkpoint file, its atomic writing and checked reading, and dataset
fingerprints.

A run directory holds ``config.json`` (the flat config and the algorithm), ``checkpoint.pt``
(everything to resume and to act: see
:meth:`mcgd_agent.training.trainer.Trainer.save_checkpoint`), ``checkpoint.pt.sha256.json``
(the SHA-256 of ``checkpoint.pt``, see :mod:`data_tools.common.digests`), ``progress.jsonl`` and
``timing.json`` (the training time so far). Every reader of a checkpoint (``mcgd eval``,
``mcgd train --resume``, the policies) goes through :func:`load_checkpoint`, which reads only
tensors and plain values (never pickled objects: :mod:`data_tools.common.tensor_files`) and refuses
a file that does not match its recorded SHA-256; a checkpoint written before digests were
recorded has no sidecar and loads unchecked. The checkpoint names the dataset by the SHA-256 of
its file, so a resume on another dataset is refused.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from data_tools.common.atomic import torch_save_to
from data_tools.common.digests import file_sha256, read_verified, write_with_digest
from data_tools.common.tensor_files import load_tensor_file

CHECKPOINT_NAME = "checkpoint.pt"
CHECKPOINT_FORMAT = "mcgd-agent-checkpoint"
CHECKPOINT_VERSION = 1

file_fingerprint = file_sha256
"""The SHA-256 of a file's bytes, as 64 hex digits (how a checkpoint names its dataset)."""


def stored_config(config_class: type, values: Mapping[str, Any]) -> Any:
    """The config a checkpoint's ``values`` describe: a field it does not hold takes the value
    runs had before the field existed (the class's ``EARLIER_DEFAULTS``), else its default.

    Raises:
        TypeError, ValueError: a field the class does not have, or a value it refuses.
    """
    earlier = getattr(config_class, "EARLIER_DEFAULTS", {})
    return config_class(**{**earlier, **values})


def save_checkpoint(directory: str | os.PathLike, payload: dict[str, Any]) -> Path:
    """Writes ``payload`` to ``directory/checkpoint.pt`` atomically (a crash leaves the old one),
    with its SHA-256 in ``checkpoint.pt.sha256.json``.

    Returns:
        the path written.

    Raises:
        NoSpaceError: the disk filled up (the old checkpoint is kept, nothing else is left).
    """
    stamped = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **payload}
    return write_with_digest(Path(directory) / CHECKPOINT_NAME, torch_save_to(stamped))


def load_checkpoint(directory: str | os.PathLike) -> dict[str, Any]:
    """The checkpoint of a run directory, checked against its recorded SHA-256 if it has one.

    Raises:
        FileNotFoundError: the directory or its checkpoint does not exist.
        DigestMismatchError: the file does not match its recorded SHA-256 (a ``ValueError``).
        UnsafeFileError: the file holds objects other than tensors and plain values (a
            ``ValueError``; nothing of it runs, see :mod:`data_tools.common.tensor_files`).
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
    data = read_verified(path, "restore it from a copy, or train again into another --out.")
    payload = load_tensor_file(data, path)
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"'{path}' is not an MCGD agent checkpoint.")
    if payload.get("version") != CHECKPOINT_VERSION:
        raise ValueError(
            f"'{path}' has checkpoint version {payload.get('version')}; this package reads "
            f"version {CHECKPOINT_VERSION}. Retrain with this version."
        )
    return payload


@contextmanager
def rebuilding_from(directory: str | os.PathLike) -> Iterator[None]:
    """Turns what a damaged or foreign checkpoint raises while configs, task and networks are
    rebuilt from it (a missing entry, a wrong type, a tensor of the wrong shape) into one
    ``ValueError`` naming the file.

    >>> with rebuilding_from("runs/a"):  # doctest: +ELLIPSIS
    ...     {}["learner"]
    Traceback (most recent call last):
    ValueError: 'runs/a/checkpoint.pt' does not hold a run this package can rebuild (KeyError: ...
    """
    try:
        yield
    except (KeyError, TypeError, IndexError, AttributeError, RuntimeError) as error:
        detail = next(iter(str(error).strip().splitlines()), "")
        raise ValueError(
            f"'{Path(directory) / CHECKPOINT_NAME}' does not hold a run this package can "
            f"rebuild ({type(error).__name__}: {detail}); it is damaged or was written by "
            "other software. Train again into another --out."
        ) from None
