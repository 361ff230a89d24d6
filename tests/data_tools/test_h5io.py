"""Reading rows of chunked HDF5 arrays in any order."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from data_tools.file_format.h5io import gather_rows


@pytest.mark.parametrize("chunks", [(4, 3), None])
def test_gather_rows_equals_numpy_indexing(tmp_path, chunks):
    values = np.arange(90, dtype=np.float32).reshape(30, 3)
    with h5py.File(tmp_path / "rows.h5", "w") as file:
        array = file.create_dataset(
            "x", data=values, chunks=chunks, compression="gzip" if chunks else None
        )
        indices = np.array([29, 0, 3, 4, 4, 17, 3, 28, 0])  # unsorted, repeats, chunk edges
        assert np.array_equal(gather_rows(array, indices), values[indices])
        assert gather_rows(array, np.array([], dtype=np.int64)).shape == (0, 3)


def test_gather_rows_reads_each_touched_chunk_once(tmp_path, monkeypatch):
    values = np.arange(40, dtype=np.int64)
    with h5py.File(tmp_path / "rows.h5", "w") as file:
        array = file.create_dataset("x", data=values, chunks=(8,))
        reads = []
        original = h5py.Dataset.__getitem__

        def counting(self, selection):
            reads.append(selection)
            return original(self, selection)

        monkeypatch.setattr(h5py.Dataset, "__getitem__", counting)
        result = gather_rows(array, np.array([39, 1, 6, 33, 9, 2]))
    assert result.tolist() == [39, 1, 6, 33, 9, 2]
    assert reads == [slice(1, 7), slice(9, 10), slice(33, 40)]  # chunks 0, 1 and 4
