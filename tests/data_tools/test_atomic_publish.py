"""Publishing written files: a target is never replaced without overwrite, even one that appears
while the file is being written, and a failed write leaves nothing behind."""

import errno
import os

import pytest

from data_tools import write_dataset
from data_tools.common.atomic import NoSpaceError, TargetExistsError, write_atomically


def test_a_target_that_appears_during_the_write_is_kept(tmp_path):
    target = tmp_path / "out.bin"
    first = bytes(range(256)) * 4

    def write_while_another_writer_publishes(temporary):
        temporary.write_bytes(b"second writer")
        write_atomically(target, lambda other: other.write_bytes(first), overwrite=False)

    with pytest.raises(TargetExistsError, match=r"'.*out\.bin' already exists; .*--overwrite"):
        write_atomically(target, write_while_another_writer_publishes, overwrite=False)
    assert target.read_bytes() == first
    assert os.listdir(tmp_path) == ["out.bin"]


def test_a_dataset_published_while_another_is_written_is_kept(
    tmp_path, episodes, open_writer, writer_options
):
    target = tmp_path / "spread.h5"
    writer = open_writer(target)
    writer.append_episodes(**episodes)
    write_dataset(target, episodes, **writer_options(quality="expert"))
    first = target.read_bytes()
    with pytest.raises(FileExistsError) as raised:
        writer.close()
    assert raised.value.errno == errno.EEXIST
    assert raised.value.filename == os.fspath(target)
    assert target.read_bytes() == first
    assert os.listdir(tmp_path) == ["spread.h5"]


def test_an_existing_target_is_refused_before_writing(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("kept")
    calls = []
    with pytest.raises(FileExistsError):
        write_atomically(target, calls.append, overwrite=False)
    assert calls == []
    assert target.read_text() == "kept"


def test_overwrite_replaces_the_target(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    write_atomically(target, lambda temporary: temporary.write_text("new"), overwrite=True)
    assert target.read_text() == "new"
    assert os.listdir(tmp_path) == ["out.txt"]


def test_without_hard_links_the_target_is_still_claimed_exclusively(tmp_path, monkeypatch):
    def no_links(source, destination):
        raise PermissionError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_links)
    target = tmp_path / "out.txt"
    write_atomically(target, lambda temporary: temporary.write_text("first"), overwrite=False)
    with pytest.raises(TargetExistsError):
        write_atomically(
            target,
            lambda temporary: (temporary.write_text("second"), target.touch()),
            overwrite=False,
        )
    assert target.read_text() == "first"
    assert os.listdir(tmp_path) == ["out.txt"]


def test_a_full_disk_names_the_file_and_leaves_nothing(tmp_path):
    target = tmp_path / "out.txt"

    def fill_the_disk(temporary):
        temporary.write_text("partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(NoSpaceError) as raised:
        write_atomically(target, fill_the_disk)
    assert raised.value.errno == errno.ENOSPC
    assert str(raised.value) == (
        f"no space left on device writing '{target}'; free space or write elsewhere."
    )
    assert os.listdir(tmp_path) == []


def test_a_full_disk_reported_through_another_error_is_recognised(tmp_path):
    def save_like_torch(temporary):
        try:
            raise OSError(errno.EDQUOT, "Disk quota exceeded")
        except OSError:
            raise RuntimeError("PytorchStreamWriter failed writing file") from None

    with pytest.raises(NoSpaceError):
        write_atomically(tmp_path / "ckpt.pt", save_like_torch)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("disk_bytes", [0, 4096, 40_000])
def test_a_dataset_on_a_full_disk_leaves_nothing(
    tmp_path, monkeypatch, make_episodes, open_writer, disk_bytes
):
    from data_tools.file_format import h5io

    written = {"bytes": 0}
    real_write = h5io._write_fully

    def write_to_a_small_disk(file, view):
        written["bytes"] += view.nbytes
        if written["bytes"] > disk_bytes:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(file, view)

    monkeypatch.setattr(h5io, "_write_fully", write_to_a_small_disk)
    target = tmp_path / "big.h5"
    with pytest.raises(NoSpaceError, match=r"^no space left on device writing '.*big\.h5'"):
        with open_writer(target) as writer:
            for seed in range(20):
                writer.append_episodes(**make_episodes([25] * 40, seed=seed))
    assert os.listdir(tmp_path) == []
