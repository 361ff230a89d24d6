"""Checks of the batch sizes users ask for, made before anything is allocated.

A batch of worlds that cannot fit in memory is refused at once with its estimated size, instead
of allocating until the machine swaps or the process is killed. The estimate is per world:

* MPE: ``MPE_BYTES_PER_WORLD`` (the state, the observations and a step's temporaries; 1.4-1.8
  kB a world measured by resident memory after three steps of 200,000 Spread or World worlds);
* MuJoCo: twice the model's and the data's buffers (each world owns a copy of the model; a
  step touches part of MuJoCo's arena too): 1.06 MB for HalfCheetah, 1.08 MB for the Ant,
  against 1.05 MB and 0.82 MB measured for 2,000 worlds.
"""

from __future__ import annotations

import operator
import os

MPE_BYTES_PER_WORLD = 4096
UNCHECKED_BYTES = 64 * 2**20
"""Requests up to 64 MiB are not checked against the available memory."""


def checked_num_worlds(num_envs: object) -> int:
    """``num_envs`` as a positive ``int``; raises ValueError for anything else (floats, bools,
    strings, zero or negative counts)."""
    return checked_count(num_envs, "num_envs")


def checked_count(value: object, name: str, minimum: int = 1) -> int:
    """``value`` as an ``int`` of at least ``minimum``, never coerced.

    Raises:
        ValueError: ``value`` is a float, bool, string or other non-integer, or below
            ``minimum`` (naming ``name``).
    """
    if isinstance(value, bool):
        raise ValueError(f"{name} must be an integer of at least {minimum}, got {value!r}.")
    try:
        count = operator.index(value)
    except TypeError:
        raise ValueError(
            f"{name} must be an integer of at least {minimum}, got {value!r} "
            f"({type(value).__name__})."
        ) from None
    if count < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {count}.")
    return count


def available_memory() -> int:
    """Bytes this process may still allocate: Linux's ``MemAvailable``, elsewhere the
    physical memory."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def check_worlds_fit(num_worlds: int, bytes_per_world: int, what: str) -> None:
    """Raises ValueError, naming the sizes and the largest batch that fits, where
    ``num_worlds`` worlds of ``what`` (e.g. ``"mcgd/Ant-2x4-v0"``) need more memory than
    is available."""
    check_fits_memory(num_worlds, bytes_per_world, f"worlds of {what}", "worlds")


def check_fits_memory(count: int, bytes_each: int, what: str, unit: str) -> None:
    """Raises ValueError where ``count`` items of ``bytes_each`` bytes (``what``, e.g.
    ``"transitions of 'spread.h5'"``; ``unit`` names them in the advice) need more memory than
    is available. A request under :data:`UNCHECKED_BYTES` is not checked: reading the
    available memory costs more than such an allocation."""
    needed = count * bytes_each
    if needed <= UNCHECKED_BYTES:
        return
    available = available_memory()
    if needed > available:
        raise ValueError(
            f"{count:,} {what} need about {_gib(needed)} of memory ({bytes_each:,} bytes "
            f"each); {_gib(available)} is available. Ask for at most "
            f"{available // bytes_each:,} {unit}."
        )


def _gib(size: int) -> str:
    return f"{size / 2**30:,.1f} GiB"
