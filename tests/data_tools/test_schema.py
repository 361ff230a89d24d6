"""The layout: chunk sizes and per-row shapes."""

from __future__ import annotations

import numpy as np
import pytest

from data_tools.file_format.schema import CHUNK_BYTES, Layout, chunk_rows, storage_options


@pytest.mark.parametrize(
    ("row_shape", "dtype", "rows"),
    [
        ((3, 18), np.float32, 4096),
        ((4, 42), np.float32, 1024),
        ((), np.float32, 65536),
        ((105,), np.float32, 2048),
        ((3,), np.float64, 32768),
    ],
)
def test_chunks_hold_at_most_one_mebibyte(row_shape, dtype, rows):
    assert chunk_rows(row_shape, dtype, 10**7) == rows
    assert rows * int(np.prod(row_shape)) * np.dtype(dtype).itemsize <= CHUNK_BYTES


def test_storage_options_make_resizable_compressed_arrays():
    options = storage_options((3, 18), np.float32, 100, "gzip")
    assert options["shape"] == (0, 3, 18) and options["maxshape"] == (None, 3, 18)
    assert options["chunks"] == (100, 3, 18)
    assert (options["compression"], options["compression_opts"]) == ("gzip", 4)
    assert "compression" not in storage_options((3,), np.float32, 100, "none")
    with pytest.raises(ValueError, match="compression must be one of"):
        storage_options((3,), np.float32, 100, "zstd")


def test_layout_lists_every_array_with_its_row_shape():
    layout = Layout(3, 18, 2, 54, {"speed": (3,), "density": ()})
    fields = layout.transition_fields()
    assert fields["observations"].row_shape == (3, 18)
    assert fields["attributes/speed"].row_shape == (3,)
    assert fields["attributes/density"].row_shape == ()
    assert fields["terminations"].dtype == np.dtype(bool)
    assert layout.episode_fields()["episodes/final_states"].row_shape == (54,)


def test_layout_rejects_other_attribute_shapes():
    with pytest.raises(ValueError, match=r"attribute 'speed' has per-step shape \(3, 3\)"):
        Layout(3, 18, 2, 54, {"speed": (3, 3)})
    with pytest.raises(ValueError, match=r"or \(3, 2\) for a per-joint one"):
        Layout(3, 18, 2, 54, {"speed": (2,)})


def test_layout_takes_per_joint_attributes():
    layout = Layout(2, 12, 3, 17, {"joint_power": (2, 3), "density": ()})
    field = layout.transition_fields()["attributes/joint_power"]
    assert (field.row_shape, field.axes) == ((2, 3), ("agents", "act_dim"))
