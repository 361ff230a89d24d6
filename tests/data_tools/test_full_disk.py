"""Writing onto a really full disk: a 1 MiB tmpfs, mounted for the test (root only).

Generation used to print a traceback and then crash the interpreter (exit 139: HDF5 closing a
file after a failed write); now it ends with a NoSpaceError naming the file, and nothing is left
on the disk. (The one-line message and exit code 2 of the ``mcgd`` command are the entry
point's, tested with it.)
"""

import os
import subprocess
import sys

import pytest
import torch

from data_tools.common.atomic import NoSpaceError
from mcgd_agent.base.checkpoint import CHECKPOINT_NAME, load_checkpoint, save_checkpoint

SEGMENTATION_FAULT = (139, -11)
"""Exit statuses of a process killed by SIGSEGV (through a shell, directly)."""


@pytest.fixture
def full_disk(tmp_path):
    """A folder on a tmpfs of 1 MiB, unmounted afterwards."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    folder = tmp_path / "disk"
    folder.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=1M", "tmpfs", str(folder)], capture_output=True
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    yield folder
    subprocess.run(["umount", str(folder)], check=True)


def test_generate_on_a_full_disk_names_the_file_and_leaves_nothing(full_disk):
    target = full_disk / "spread.h5"
    command = [
        *(sys.executable, "-m", "mcgd_agent.commands.cli", "data", "generate", "mcgd/Spread-v0"),
        *("--quality", "expert", "--episodes", "2000", "-o", str(target), "--quiet"),
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode not in (0, *SEGMENTATION_FAULT), result.stderr
    assert f"no space left on device writing '{target}'" in result.stderr
    assert os.listdir(full_disk) == []


def test_a_checkpoint_on_a_full_disk_keeps_the_old_one(full_disk):
    small = torch.zeros(16)
    save_checkpoint(full_disk, {"weights": small})
    before = sorted(os.listdir(full_disk))
    with pytest.raises(NoSpaceError) as raised:
        save_checkpoint(full_disk, {"weights": torch.zeros(1 << 19)})  # 2 MiB
    assert str(raised.value) == (
        f"no space left on device writing '{full_disk / CHECKPOINT_NAME}'; free space or write "
        "elsewhere."
    )
    assert sorted(os.listdir(full_disk)) == before == [CHECKPOINT_NAME, "checkpoint.pt.sha256.json"]
    assert torch.equal(load_checkpoint(full_disk)["weights"], small)
