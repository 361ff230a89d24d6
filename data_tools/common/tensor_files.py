"""Torch files read as data: tensors and plain values (dicts, lists, numbers, strings), never
pickled objects.

``torch.load(..., weights_only=False)`` runs whatever a file's pickle names, so a checkpoint or
a behaviour snapshot from someone else could run code on load, whether or not its SHA-256
matches (a digest proves the bytes are intact, not who wrote them). Every torch file the suite
reads goes through :func:`load_tensor_file`, which unpickles only what
``weights_only=True`` allows. Every file the suite has written, in every version (checkpoints,
behaviour snapshots, shipped policies), holds only such values.

>>> import io, torch
>>> buffer = io.BytesIO()
>>> torch.save({"step": 3, "weights": torch.ones(2)}, buffer)
>>> load_tensor_file(buffer.getvalue(), "state.pt")["step"]
3
"""

from __future__ import annotations

import io
import os
import pickle
from typing import Any


class UnsafeFileError(ValueError):
    """A torch file holds something other than tensors and plain values; it is not loaded."""


def load_tensor_file(data: bytes, path: str | os.PathLike) -> Any:
    """The tensors and plain values that the torch file ``data`` (read from ``path``) holds,
    on the CPU.

    Raises:
        UnsafeFileError: the file's pickle names other objects (classes, functions), which
            would run code if loaded; nothing of it is run.
        ValueError: ``data`` is not a readable torch file.
    """
    import torch

    try:
        return torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        reason = _unpickler_reason(str(error))
        raise UnsafeFileError(
            f"'{path}' holds objects other than tensors and plain values ({reason}); the suite "
            "loads no code from data files. Use a file this suite wrote, or train again."
        ) from None
    except Exception as error:  # torch raises several types for unreadable files
        raise ValueError(f"'{path}' is not a readable torch file ({error}).") from None


def _unpickler_reason(message: str) -> str:
    """What torch's weights-only unpickler refused (e.g. ``unsupported GLOBAL posix.system``),
    without its advice to load the file unsafely."""
    for line in message.splitlines():
        if "GLOBAL" in line or "WeightsUnpickler error" in line:
            return line.strip().rstrip(".")
    return "objects the weights-only unpickler refuses"
