"""A command resolves its ``--device`` once, at its start, and hands the ``torch.device`` down,
and reads (and hashes) a run's checkpoint once: ``mcgd train`` (a new run and ``--resume``) and
``mcgd eval`` of a run."""

from __future__ import annotations

from pathlib import Path

import pytest

from mcgd_agent.base import checkpoint as checkpoint_module
from mcgd_agent.base import device as device_module
from mcgd_agent.commands.cli import main

from .agent_testing import write_scripted_spread
from .test_cli_user_errors import TINY_MCGD


@pytest.fixture
def name_resolutions(monkeypatch) -> list[str]:
    """The names :func:`mcgd_agent.base.device.resolve_device` resolves from now on."""
    names: list[str] = []
    resolve = device_module._resolved_name

    def counted(name: str):
        names.append(name)
        return resolve(name)

    monkeypatch.setattr(device_module, "_resolved_name", counted)
    return names


@pytest.fixture
def checkpoint_reads(monkeypatch) -> list[Path]:
    """The checkpoint files read (and checked against their SHA-256) from now on."""
    reads: list[Path] = []
    read = checkpoint_module.read_verified

    def counted(path, *arguments, **keywords):
        reads.append(Path(path))
        return read(path, *arguments, **keywords)

    monkeypatch.setattr(checkpoint_module, "read_verified", counted)
    return reads


def test_train_resume_and_eval_each_resolve_the_device_and_read_the_run_once(
    tmp_path: Path, name_resolutions, checkpoint_reads
):
    dataset = write_scripted_spread(tmp_path / "spread.h5", 4, seed=0)
    run = tmp_path / "run"
    train = ["train", "--dataset", str(dataset), "--out", str(run), *TINY_MCGD]
    assert main([*train, "--steps", "1", "--device", "auto"]) == 0
    assert name_resolutions == ["auto"]
    assert checkpoint_reads == []
    assert main([*train, "--steps", "2", "--resume"]) == 0
    assert name_resolutions == ["auto", "cpu"]
    assert checkpoint_reads == [run / "checkpoint.pt"]
    evaluate = ["eval", "--policy", str(run), "--episodes", "1", "--seeds", "0", "--no-progress"]
    assert main(evaluate) == 0
    assert name_resolutions == ["auto", "cpu", "cpu"]
    assert checkpoint_reads == [run / "checkpoint.pt"] * 2
