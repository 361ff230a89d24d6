"""Where training and acting run: ``"cpu"``, ``"cuda"`` or ``"auto"`` (CUDA where torch finds
it, else the CPU), checked before any work starts.

>>> import torch
>>> resolve_device("cpu")
device(type='cpu')
>>> resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Union

if TYPE_CHECKING:  # torch is imported on first use, so the mcgd command's options stay free of it
    import torch
    from torch import nn

DEVICES = ("cpu", "cuda", "auto")
"""The names ``--device`` takes (a program may also pass ``"cuda:1"`` or a ``torch.device``)."""

Device = Union[str, "torch.device"]
"""A device as :func:`resolve_device` reads it."""


def resolve_device(device: Device = "cpu") -> torch.device:
    """The torch device ``device`` names, ``"auto"`` meaning CUDA if available, else the CPU;
    a ``torch.device`` is resolved already and comes back as it is. A command resolves its
    ``--device`` once, at its start, and hands the ``torch.device`` down.

    Raises:
        ValueError: an unknown name, or CUDA asked for where torch finds none (one line, with
            the fix).
    """
    import torch

    if isinstance(device, torch.device):
        return device
    return _resolved_name(device)


def _resolved_name(device: str) -> torch.device:
    """:func:`resolve_device` of a name (``"cpu"``, ``"cuda:1"``, ``"auto"`` ...)."""
    import torch

    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        resolved = torch.device(device)
    except (RuntimeError, TypeError):
        raise ValueError(
            f"unknown device {device!r}; choose one of {', '.join(DEVICES)}."
        ) from None
    if resolved.type not in ("cpu", "cuda"):
        raise ValueError(f"device {device!r} is not supported; choose one of {', '.join(DEVICES)}.")
    if resolved.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(
            f"--device {device}: torch {torch.__version__} finds no CUDA device on this machine; "
            "pass --device cpu, or --device auto to use CUDA only where it exists."
        )
    if resolved.type == "cuda" and (resolved.index or 0) >= torch.cuda.device_count():
        raise ValueError(
            f"--device {device}: this machine has {torch.cuda.device_count()} CUDA device(s); "
            "pass --device cuda (the first one) or a smaller index."
        )
    return resolved


def module_device(module: nn.Module) -> torch.device:
    """The device of ``module``'s parameters (the CPU for a module without any)."""
    import torch

    return next(module.parameters(), torch.empty(0)).device
