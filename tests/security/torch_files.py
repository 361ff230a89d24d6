"""Changing a torch file as someone who can write it would: the payload replaced, and its SHA-256
sidecar rewritten to match, so only the suite's reading of the contents stands between the file
and the code."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import torch

from data_tools.common.atomic import torch_save_to
from data_tools.common.digests import write_with_digest


def rewrite_with_digest(
    source: Path, change: Callable[[dict], dict], destination: Path | None = None
) -> None:
    """Writes ``change`` of what the torch file ``source`` holds to ``destination`` (default:
    ``source`` itself), with a matching SHA-256 sidecar."""
    payload = torch.load(source, weights_only=True)
    write_with_digest(destination or source, torch_save_to(change(payload)))
