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


def checked_num_worlds(num_envs: object) -> int:
    """``num_envs`` as a positive ``int``; raises ValueError for anything else (floats, bools,
    strings, zero or negative counts)."""
    if isinstance(num_envs, bool):
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}.")
    try:
        count = operator.index(num_envs)
    except TypeError:
        raise ValueError(
            f"num_envs must be a positive integer, got {num_envs!r} ({type(num_envs).__name__})."
        ) from None
    if count < 1:
        raise ValueError(f"num_envs must be at least 1, got {count}.")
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
    needed, available = num_worlds * bytes_per_world, available_memory()
    if needed > available:
        raise ValueError(
            f"{num_worlds:,} worlds of {what} need about {_gib(needed)} of memory "
            f"({bytes_per_world:,} bytes a world); {_gib(available)} is available. "
            f"Ask for at most {available // bytes_per_world:,} worlds."
        )


def _gib(size: int) -> str:
    return f"{size / 2**30:,.1f} GiB"
