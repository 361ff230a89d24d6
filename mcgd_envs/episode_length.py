"""The ``max_cycles=`` keyword every task takes: the steps after which an episode is truncated."""

from __future__ import annotations


def check_max_cycles(max_cycles: int) -> int:
    """``max_cycles`` as an ``int``; raises ValueError unless it is a positive integer."""
    if int(max_cycles) != max_cycles or max_cycles < 1:
        raise ValueError(f"max_cycles must be a positive integer, got {max_cycles!r}.")
    return int(max_cycles)
