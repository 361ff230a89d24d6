"""The process's memory allocator, set for training: freed memory is kept for the next step.

A training step allocates and frees the same large activations and gradients at every update.
glibc's ``malloc`` serves blocks above its (adaptive) ``mmap`` threshold with fresh pages from
the kernel and gives them back when they are freed, so every update page-faults them in again:
thousands of page faults per update, each zeroing a page. :func:`keep_freed_memory` raises the
threshold and the trim threshold so those blocks stay in the heap and are reused. It changes
where memory comes from, never what is computed.

Elsewhere than on glibc (macOS, musl) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
"""glibc's ``mallopt`` parameters (``malloc.h``)."""
MMAP_THRESHOLD_BYTES = 32 * 2**20
"""Blocks below 32 MiB (glibc's largest threshold on 64-bit systems) come from the heap."""
TRIM_THRESHOLD_BYTES = 2**30
"""Up to 1 GiB of freed memory at the top of the heap is kept rather than returned."""


@functools.cache
def keep_freed_memory() -> bool:
    """Sets glibc's thresholds (once per process); returns whether they were set."""
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    )
