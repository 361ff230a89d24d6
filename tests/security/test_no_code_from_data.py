"""No code runs from a data file: a checkpoint or behaviour snapshot whose pickle names a callable
is refused before anything of it runs, with or without a matching SHA-256 sidecar, and every
torch file the suite has shipped or written loads without unpickling objects."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from data_tools.behavior.policy import BehaviorPolicy
from data_tools.behavior.trainer import BehaviorTrainer
from data_tools.common.tensor_files import UnsafeFileError, load_tensor_file
from mcgd_agent.base.checkpoint import CHECKPOINT_NAME, load_checkpoint
from mcgd_agent.training.trainer import Trainer

from ..agent.agent_testing import TINY_TRAIN, write_scripted_spread
from ..agent.baselines.baseline_testing import TINY_CONFIGS
from ..data_tools.test_behavior_training import SHORT
from .torch_files import rewrite_with_digest

REPOSITORY = Path(__file__).resolve().parents[2]
BC = TINY_CONFIGS["bc"]


class FileCreator:
    """Unpickling this creates ``marker``: the stand-in for any code a file could run."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def poisoned(payload: dict, marker: Path) -> dict:
    """``payload`` with an entry whose unpickling would create ``marker``."""
    return {**payload, "extra": FileCreator(marker)}


def test_a_pickled_callable_is_refused_and_never_called(tmp_path):
    marker = tmp_path / "ran"
    buffer = io.BytesIO()
    torch.save(poisoned({"weights": torch.ones(2)}, marker), buffer)
    with pytest.raises(UnsafeFileError, match=r"'state\.pt' holds objects other than tensors"):
        load_tensor_file(buffer.getvalue(), "state.pt")
    assert not marker.exists()


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    dataset = write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 4, seed=0)
    run = tmp_path_factory.mktemp("run")
    assert Trainer(dataset, run, "bc", TINY_TRAIN, BC).train(progress=False)
    return dataset, run


def poison_checkpoint(run: Path, marker: Path) -> None:
    """Rewrites ``run``'s checkpoint with a poisoned entry and a matching SHA-256 sidecar."""
    rewrite_with_digest(run / CHECKPOINT_NAME, lambda payload: poisoned(payload, marker))


def test_a_poisoned_checkpoint_with_a_matching_digest_is_refused(trained_run, tmp_path):
    dataset, run = trained_run
    marker = tmp_path / "ran"
    poison_checkpoint(run, marker)
    with pytest.raises(UnsafeFileError, match=CHECKPOINT_NAME):
        load_checkpoint(run)
    with pytest.raises(UnsafeFileError):
        Trainer.resume(dataset, run)
    assert not marker.exists()


@pytest.mark.parametrize("command", ["eval", "train"])
def test_the_commands_refuse_a_poisoned_checkpoint_in_one_line(command, tmp_path):
    dataset = write_scripted_spread(tmp_path / "spread.h5", 4, seed=0)
    run, marker = tmp_path / "run", tmp_path / "ran"
    assert Trainer(dataset, run, "bc", TINY_TRAIN, BC).train(progress=False)
    poison_checkpoint(run, marker)
    arguments = {
        "eval": ["eval", "--policy", str(run), "--episodes", "1", "--seeds", "0"],
        "train": ["train", "--dataset", str(dataset), "--out", str(run), "--resume"],
    }[command]
    done = subprocess.run(
        [sys.executable, "-m", "mcgd_agent.commands.cli", *arguments, "--no-progress"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert done.returncode == 2
    error = done.stderr.strip()
    assert "\n" not in error and "holds objects other than tensors" in error
    assert not marker.exists()


def test_a_poisoned_behaviour_snapshot_is_refused(tmp_path):
    marker = tmp_path / "ran"
    shipped = REPOSITORY / "data_tools/behavior/policies/spread/expert.pt"
    path = tmp_path / "step_000000200.pt"
    rewrite_with_digest(shipped, lambda snapshot: poisoned(snapshot, marker), path)
    with pytest.raises(UnsafeFileError, match="step_000000200.pt"):
        BehaviorPolicy.load(path)
    assert not marker.exists()


def test_a_poisoned_behaviour_checkpoint_is_refused_on_resume(tmp_path):
    marker = tmp_path / "ran"
    BehaviorTrainer(SHORT, tmp_path).train(progress=False)
    rewrite_with_digest(tmp_path / "checkpoint.pt", lambda state: poisoned(state, marker))
    with pytest.raises(UnsafeFileError, match="checkpoint.pt"):
        BehaviorTrainer(SHORT, tmp_path).resume()
    assert not marker.exists()


@pytest.mark.parametrize(
    "path",
    sorted(
        str(path.relative_to(REPOSITORY))
        for folder in ("data_tools/behavior/policies", "tests/agent/previous_layout")
        for path in (REPOSITORY / folder).rglob("*.pt")
    ),
)
def test_every_shipped_and_earlier_torch_file_loads_as_plain_data(path):
    loaded = load_tensor_file((REPOSITORY / path).read_bytes(), path)
    assert isinstance(loaded, dict) and loaded
