"""Opening dataset files for reading, and reading rows from chunked HDF5 arrays.

Low-level HDF5 failures (a truncated file, random bytes, an unreadable chunk) surface as
:class:`~data_tools.errors.CorruptDatasetError` naming the file.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

import h5py
import numpy as np

from data_tools.errors import REGENERATE_HINT, CorruptDatasetError

_CONTIGUOUS_BLOCK_ROWS = 4096
"""Rows read at once from an unchunked array when gathering."""


def open_for_reading(path: str | os.PathLike) -> h5py.File:
    """Opens ``path`` read-only.

    Raises:
        FileNotFoundError: there is no file at ``path``.
        CorruptDatasetError: the file is not HDF5 or is truncated.
    """
    if not os.path.isfile(path):
        raise FileNotFoundError(f"No dataset file at '{os.fspath(path)}'; check the path.")
    with reading_errors_as_corrupt(path):
        return h5py.File(path, "r")


@contextlib.contextmanager
def reading_errors_as_corrupt(path: str | os.PathLike) -> Iterator[None]:
    """Turns h5py's ``OSError`` / ``RuntimeError`` inside the block into
    :class:`CorruptDatasetError` naming ``path``."""
    try:
        yield
    except FileNotFoundError:
        raise
    except (OSError, RuntimeError) as error:
        raise CorruptDatasetError(
            path,
            f"is not a readable HDF5 file (truncated or corrupt: {_first_line(error)}). "
            + REGENERATE_HINT,
        ) from None


def gather_rows(array: h5py.Dataset, indices: np.ndarray) -> np.ndarray:
    """Rows ``array[indices]`` for indices in any order, repeats allowed.

    Reads each touched chunk once, as one contiguous slice from the first to the last wanted row
    inside it, so the cost is one chunk decompression per distinct chunk touched.

    Args:
        array: an HDF5 array with leading dim ``T``.
        indices: int array ``(K,)`` of rows in ``[0, T)``.

    Returns:
        array ``(K, *array.shape[1:])`` in the order of ``indices``.
    """
    unique, inverse = np.unique(np.asarray(indices, dtype=np.int64), return_inverse=True)
    out = np.empty((unique.size, *array.shape[1:]), dtype=array.dtype)
    if unique.size == 0:
        return out
    rows_per_chunk = array.chunks[0] if array.chunks else _CONTIGUOUS_BLOCK_ROWS
    chunk_ids = unique // rows_per_chunk
    starts = np.concatenate(([0], np.flatnonzero(np.diff(chunk_ids)) + 1))
    stops = np.append(starts[1:], unique.size)
    for start, stop in zip(starts.tolist(), stops.tolist()):
        first, last = int(unique[start]), int(unique[stop - 1])
        block = array[first : last + 1]
        out[start:stop] = block[unique[start:stop] - first]
    return out[inverse]


def _first_line(error: BaseException) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__
