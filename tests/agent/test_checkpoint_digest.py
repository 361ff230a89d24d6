"""Checkpoints carry their SHA-256: a damaged file is refused by every reader, naming the file."""

import json

import pytest
import torch

from data_tools.common.digests import DigestMismatchError, digest_path, file_sha256
from mcgd_agent import MCGDPolicy
from mcgd_agent.base.checkpoint import CHECKPOINT_NAME, load_checkpoint, save_checkpoint
from mcgd_agent.commands.cli import main
from mcgd_agent.training.algorithms import load_policy
from mcgd_agent.training.trainer import Trainer

from .agent_testing import TINY, TINY_TRAIN, write_scripted_spread

WEIGHTS = torch.arange(4096, dtype=torch.float32).reshape(64, 64) / 7.0


def flip_one_byte(path, offset=None):
    data = bytearray(path.read_bytes())
    offset = len(data) // 2 if offset is None else offset
    data[offset] ^= 0x40
    path.write_bytes(bytes(data))


def test_the_sidecar_records_the_checkpoint_digest(tmp_path):
    first = save_checkpoint(tmp_path, {"weights": WEIGHTS})
    first_digest = file_sha256(first)
    save_checkpoint(tmp_path, {"weights": WEIGHTS + 1})
    record = json.loads(digest_path(tmp_path / CHECKPOINT_NAME).read_text())
    assert record == {
        "file": CHECKPOINT_NAME,
        "sha256": file_sha256(tmp_path / CHECKPOINT_NAME),
        "previous_sha256": first_digest,
    }
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        CHECKPOINT_NAME,
        "checkpoint.pt.sha256.json",
    ]


def test_an_intact_checkpoint_loads(tmp_path):
    save_checkpoint(tmp_path, {"weights": WEIGHTS})
    assert torch.equal(load_checkpoint(tmp_path)["weights"], WEIGHTS)


def test_a_checkpoint_with_one_flipped_byte_is_refused_naming_the_file(tmp_path):
    path = save_checkpoint(tmp_path, {"weights": WEIGHTS})
    flip_one_byte(path)
    with pytest.raises(DigestMismatchError) as raised:
        load_checkpoint(tmp_path)
    message = str(raised.value)
    assert isinstance(raised.value, ValueError)
    assert message.startswith(
        f"'{path}' does not match the SHA-256 recorded in '{path}.sha256.json'"
    )
    assert "restore it from a copy, or train again" in message
    assert "\n" not in message


def test_a_checkpoint_written_before_digests_loads_unchecked(tmp_path):
    save_checkpoint(tmp_path, {"weights": WEIGHTS})
    digest_path(tmp_path / CHECKPOINT_NAME).unlink()
    assert torch.equal(load_checkpoint(tmp_path)["weights"], WEIGHTS)


def test_the_old_checkpoint_loads_after_a_crash_between_the_two_renames(tmp_path):
    path = save_checkpoint(tmp_path, {"weights": WEIGHTS})
    old_bytes = path.read_bytes()
    save_checkpoint(tmp_path, {"weights": WEIGHTS + 1})
    path.write_bytes(old_bytes)  # the sidecar was published, the new checkpoint not yet
    assert torch.equal(load_checkpoint(tmp_path)["weights"], WEIGHTS)


@pytest.fixture(scope="module")
def damaged_run(tmp_path_factory):
    """A trained run whose checkpoint then had one byte flipped, and its dataset."""
    dataset = write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 4, seed=0)
    run = tmp_path_factory.mktemp("run")
    assert Trainer(dataset, run, "mcgd", TINY_TRAIN, TINY).train(progress=False)
    flip_one_byte(run / CHECKPOINT_NAME)
    return dataset, run


def test_resume_refuses_a_damaged_checkpoint(damaged_run):
    dataset, run = damaged_run
    with pytest.raises(DigestMismatchError, match=f"'{run / CHECKPOINT_NAME}' does not match"):
        Trainer.resume(dataset, run)


def test_evaluation_refuses_a_damaged_checkpoint(damaged_run):
    _, run = damaged_run
    with pytest.raises(DigestMismatchError, match=f"'{run / CHECKPOINT_NAME}' does not match"):
        MCGDPolicy.load(run, seed=0)


def test_loading_a_runs_policy_reads_and_hashes_its_checkpoint_once(tmp_path, monkeypatch):
    dataset, run = write_scripted_spread(tmp_path / "spread.h5", 4, seed=0), tmp_path / "run"
    assert Trainer(dataset, run, "mcgd", TINY_TRAIN, TINY).train(progress=False)
    reads = []
    original = load_checkpoint

    def counted(directory):
        reads.append(directory)
        return original(directory)

    monkeypatch.setattr("mcgd_agent.base.checkpoint.load_checkpoint", counted)
    monkeypatch.setattr("mcgd_agent.base.joint_policy.load_checkpoint", counted)
    policy = load_policy(run, seed=0)
    assert policy.task.num_agents == 3 and len(reads) == 1


def test_resuming_a_run_reads_and_hashes_its_checkpoint_once(tmp_path, monkeypatch):
    dataset, run = write_scripted_spread(tmp_path / "spread.h5", 4, seed=0), tmp_path / "run"
    assert Trainer(dataset, run, "mcgd", TINY_TRAIN, TINY).train(progress=False)
    reads = []

    def counted(directory):
        reads.append(directory)
        return load_checkpoint(directory)

    monkeypatch.setattr("mcgd_agent.base.checkpoint.load_checkpoint", counted)
    monkeypatch.setattr("mcgd_agent.training.trainer.load_checkpoint", counted)
    more = str(TINY_TRAIN.steps + 2)
    arguments = ["train", "--dataset", str(dataset), "--out", str(run), "--resume", "--steps", more]
    assert main([*arguments, "--no-progress"]) == 0
    assert len(reads) == 1
