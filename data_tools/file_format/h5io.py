"""Opening dataset files for reading and for writing, and reading rows from chunked HDF5 arrays.

Low-level HDF5 failures (a truncated file, random bytes, an unreadable chunk) surface as
:class:`~data_tools.file_format.errors.CorruptDatasetError` naming the file. A file is read only if
every member is stored inside it (:func:`check_self_contained`): HDF5 can make a member of one file
read another file (external links, virtual datasets, external raw storage), which would let a
dataset from someone else carry the bytes of any file on the reader's machine into an export,
or read as zeros where its source is missing.

A file being written (:class:`HDF5Output`) goes through a Python file object that hides a failed
write (a full disk) from HDF5 and keeps it for the caller to raise: HDF5 2.0, after a failed
write, can crash the interpreter (segmentation fault) when the file or one of its arrays is
closed or freed.
"""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Iterator

import h5py
import numpy as np

from data_tools.file_format.errors import REGENERATE_HINT, CorruptDatasetError, ExternalDataError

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
        file = h5py.File(path, "r")
        try:
            check_self_contained(file, path)
        except BaseException:
            file.close()
            raise
        return file


def check_self_contained(file: h5py.File, path: str | os.PathLike) -> None:
    """Refuses a file with a member stored outside it.

    Raises:
        ExternalDataError: an external link, a virtual dataset, or a dataset with external raw
            storage, named with its place in the file.
    """

    def problem(name: str, link: h5py.HardLink | h5py.SoftLink | h5py.ExternalLink) -> str | None:
        """What keeps member ``name`` outside the file (``None``: nothing; iteration stops at
        the first problem)."""
        if isinstance(link, h5py.ExternalLink):
            return f"member '{name}' is an external link to '{link.filename}:{link.path}'"
        member = file.get(name) if isinstance(link, h5py.HardLink) else None
        if isinstance(member, h5py.Dataset) and member.is_virtual:
            return f"member '{name}' is a virtual dataset (its data lie in other files)"
        if isinstance(member, h5py.Dataset) and member.external:
            return f"member '{name}' keeps its data in external files"
        return None

    found = file.visititems_links(problem)
    if found is not None:
        raise ExternalDataError(
            path, f"{found}; the suite reads only data stored inside the file. " + REGENERATE_HINT
        )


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


class _AbandonableFile(io.FileIO):
    """A raw file that keeps its first failed write as :attr:`write_error` instead of raising
    it, and from then on (or once :attr:`abandoned` is set) takes every write as done without
    writing: HDF5, which writes through it, never sees a write fail."""

    abandoned = False
    write_error: OSError | None = None

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        if not self.abandoned:
            try:
                _write_fully(self, view)
            except OSError as error:
                self.write_error, self.abandoned = error, True
        return view.nbytes


def _write_fully(file: io.FileIO, view: memoryview) -> None:
    """Writes all of ``view`` at the position of ``file`` (a raw write may write only part)."""
    written = 0
    while written < view.nbytes:
        written += io.FileIO.write(file, view[written:])


class HDF5Output:
    """A new HDF5 file at ``path`` (replacing any file there), open for writing as ``file``.

    A write that fails (a full disk) is not reported by the HDF5 call that made it, which
    carries on as if it had succeeded; :meth:`raise_write_error` raises it, and :meth:`close`
    too, after HDF5 has closed the file.

    >>> output = HDF5Output(temporary)  # doctest: +SKIP
    >>> output.file.create_dataset("x", data=np.zeros(3))  # doctest: +SKIP
    >>> output.close()  # or output.discard() to give it up  # doctest: +SKIP
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = os.fspath(path)
        self._raw = _AbandonableFile(self.path, "w+")
        try:
            self.file = h5py.File(self._raw, "w")
        except BaseException:
            self._raw.close()
            raise

    @property
    def write_error(self) -> OSError | None:
        """The first write to the disk that failed, or ``None``."""
        return self._raw.write_error

    def raise_write_error(self) -> None:
        """Raises :attr:`write_error`, if any."""
        if self._raw.write_error is not None:
            raise self._raw.write_error

    def close(self) -> None:
        """Writes everything HDF5 still holds, closes the file and flushes it to disk.

        Raises:
            OSError: a write failed, now or before (the file is closed but incomplete).
        """
        self.file.close()
        self.raise_write_error()
        os.fsync(self._raw.fileno())
        self._raw.close()

    def discard(self) -> None:
        """Closes the file without writing anything more to it (its content is left undefined;
        the caller deletes it)."""
        self._raw.abandoned = True
        with contextlib.suppress(Exception):
            self.file.close()
        self._raw.close()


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
