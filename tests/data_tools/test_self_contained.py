"""A dataset file is read only if every member is stored inside it: an external link, a virtual
dataset or external raw storage is refused by ``data_tools.load``, ``validate`` and ``mcgd data``
before any of the other file is read."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

import data_tools
from mcgd_agent.commands.cli import main


def with_member(dataset_path, tmp_path, kind: str):
    """A copy of ``dataset_path`` whose ``rewards`` member is replaced by one of ``kind`` that
    reads ``secret.h5`` (or the raw file ``secret.bin``) beside it."""
    path = tmp_path / f"{kind}.h5"
    shutil.copy(dataset_path, path)
    with h5py.File(path, "a") as file:
        shape, dtype = file["rewards"].shape, file["rewards"].dtype
        secret = np.arange(np.prod(shape), dtype=dtype).reshape(shape)
        source, raw = tmp_path / "secret.h5", tmp_path / "secret.bin"
        with h5py.File(source, "w") as secret_file:
            secret_file["rewards"] = secret
        secret.tofile(raw)
        del file["rewards"]
        if kind == "external-link":
            file["rewards"] = h5py.ExternalLink(str(source), "/rewards")
        elif kind == "virtual":
            layout = h5py.VirtualLayout(shape=shape, dtype=dtype)
            layout[...] = h5py.VirtualSource(str(source), "rewards", shape=shape)
            file.create_virtual_dataset("rewards", layout)
        else:
            external = [(str(raw), 0, h5py.h5f.UNLIMITED)]
            file.create_dataset("rewards", shape, dtype, external=external)
    return path


KINDS = {
    "external-link": "is an external link to",
    "virtual": "is a virtual dataset",
    "external-storage": "keeps its data in external files",
}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_a_member_stored_outside_the_file_is_refused(kind, dataset_path, tmp_path):
    path = with_member(dataset_path, tmp_path, kind)
    message = f"member 'rewards' {KINDS[kind]}"
    with pytest.raises(data_tools.ExternalDataError, match=message):
        data_tools.load(path)
    with pytest.raises(data_tools.ExternalDataError, match=message):
        data_tools.load(path, in_memory=False)
    with pytest.raises(data_tools.ExternalDataError, match=message):
        data_tools.validate(path)


@pytest.mark.parametrize("command", ["validate", "info"])
def test_mcgd_data_refuses_it_in_one_line(command, dataset_path, tmp_path, capsys):
    path = with_member(dataset_path, tmp_path, "external-link")
    assert main(["data", command, str(path)]) == 2
    error = capsys.readouterr().err.strip()
    assert "\n" not in error and "the suite reads only data stored inside the file" in error


def test_the_intact_file_still_loads(dataset_path):
    assert data_tools.load(dataset_path).num_transitions == 20
