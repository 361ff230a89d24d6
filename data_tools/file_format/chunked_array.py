"""Building a resizable HDF5 array along its first axis, one whole chunk at a time."""

from __future__ import annotations

from collections.abc import Iterator

import h5py
import numpy as np

from data_tools.file_format.schema import MAX_CHUNK_ROWS, Field, chunk_rows, storage_options


class ChunkedArrayBuilder:
    """One resizable HDF5 array filled in whole chunks.

    Rows are buffered until a full chunk is available, so every chunk is compressed once.
    The array is created at the first write, with its chunk length clipped to the rows known
    then: a file smaller than one chunk gets one chunk of exactly its size.
    """

    def __init__(self, file: h5py.File, name: str, row_field: Field, compression: str) -> None:
        self._file, self._name, self._field, self._compression = file, name, row_field, compression
        self._chunk = chunk_rows(row_field.row_shape, row_field.dtype, MAX_CHUNK_ROWS)
        self._pending: list[np.ndarray] = []
        self._pending_rows = 0
        self._array: h5py.Dataset | None = None

    def append(self, rows: np.ndarray) -> None:
        """Queues a copy of ``rows`` (leading dim: rows; the caller may reuse its buffer) and
        writes every whole chunk now available."""
        self._pending.append(np.array(rows, copy=True))
        self._pending_rows += len(rows)
        if self._pending_rows >= self._chunk:
            self._write(self._pending_rows - self._pending_rows % self._chunk)

    def blocks(self) -> Iterator[np.ndarray]:
        """Every row appended so far, in order, in blocks (read back from the file, then the
        buffer)."""
        if self._array is not None:
            for start in range(0, len(self._array), self._chunk):
                yield self._array[start : start + self._chunk]
        yield from self._pending

    def finish(self) -> None:
        """Writes the rows still queued (the last, partial chunk)."""
        if self._pending_rows:
            self._write(self._pending_rows)

    def _write(self, count: int) -> None:
        data = np.concatenate(self._pending)
        if self._array is None:
            options = storage_options(
                self._field.row_shape, self._field.dtype, len(data), self._compression
            )
            self._array = self._file.create_dataset(self._name, **options)
        old = len(self._array)
        self._array.resize(old + count, axis=0)
        self._array[old:] = data[:count]
        self._pending = [data[count:]]
        self._pending_rows = len(data) - count
