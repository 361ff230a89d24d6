"""A tampered or foreign checkpoint, or a damaged ``progress.jsonl``, is one error line naming
the file in every command that reads it, never a traceback."""

from __future__ import annotations

import pytest
import torch

from mcgd_agent.base.checkpoint import CHECKPOINT_NAME
from mcgd_agent.commands.cli import main
from mcgd_agent.training.trainer import Trainer

from ..agent.agent_testing import TINY_TRAIN, write_scripted_spread
from ..agent.baselines.baseline_testing import TINY_CONFIGS
from .torch_files import rewrite_with_digest


def without(payload: dict, key: str) -> dict:
    return {name: value for name, value in payload.items() if name != key}


def with_wrong_shapes(payload: dict) -> dict:
    actors = dict(payload["learner"]["actors"])
    name = next(name for name in actors if name.endswith("weight"))
    actors[name] = torch.zeros(1)
    return {**payload, "learner": {**payload["learner"], "actors": actors}}


TAMPERINGS = {
    "no learner": lambda payload: without(payload, "learner"),
    "no algorithm": lambda payload: without(payload, "algo"),
    "an unknown config field": lambda payload: {
        **payload,
        "algo_config": {**payload["algo_config"], "no_such_field": 1},
    },
    "a weight of the wrong shape": with_wrong_shapes,
}
RESUME_ONLY = {
    "a number for the training config": lambda payload: {**payload, "train_config": 7},
    "a string for the dataset record": lambda payload: {**payload, "dataset": "spread.h5"},
}
"""Tamperings of what only a resume reads (a policy needs no training config or dataset)."""


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 4, seed=0)


def tampered_run(dataset, folder, tampering) -> None:
    assert Trainer(dataset, folder, "bc", TINY_TRAIN, TINY_CONFIGS["bc"]).train(progress=False)
    rewrite_with_digest(folder / CHECKPOINT_NAME, tampering)


def only_error_line(capsys, command: str) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mcgd {command}: error: "), lines
    return lines[0]


@pytest.mark.parametrize("tampering", sorted(TAMPERINGS))
def test_a_tampered_checkpoint_is_one_line_in_eval_and_resume(tampering, dataset, tmp_path, capsys):
    run = tmp_path / "run"
    tampered_run(dataset, run, TAMPERINGS[tampering])
    evaluate = ["eval", "--policy", str(run), "--episodes", "1", "--seeds", "0", "--no-progress"]
    assert main(evaluate) == 2
    assert f"'{run / CHECKPOINT_NAME}'" in only_error_line(capsys, "eval")
    resume = ["train", "--dataset", str(dataset), "--out", str(run), "--algo", "bc"]
    assert main([*resume, "--resume", "--no-progress"]) == 2
    assert f"'{run / CHECKPOINT_NAME}'" in only_error_line(capsys, "train")


@pytest.mark.parametrize("tampering", sorted(RESUME_ONLY))
def test_a_tampered_checkpoint_is_one_line_in_resume(tampering, dataset, tmp_path, capsys):
    run = tmp_path / "run"
    tampered_run(dataset, run, RESUME_ONLY[tampering])
    resume = ["train", "--dataset", str(dataset), "--out", str(run), "--algo", "bc"]
    assert main([*resume, "--resume", "--no-progress"]) == 2
    assert f"'{run / CHECKPOINT_NAME}'" in only_error_line(capsys, "train")


@pytest.mark.parametrize("line", ["{not json", '{"kind": "eval"}', "[3]"])
def test_a_damaged_progress_log_names_its_file_and_line(line, dataset, tmp_path, capsys):
    run = tmp_path / "run"
    assert Trainer(dataset, run, "bc", TINY_TRAIN, TINY_CONFIGS["bc"]).train(progress=False)
    progress = run / "progress.jsonl"
    progress.write_text(progress.read_text() + line + "\n")
    assert main(["plot", "curves", str(run), "-o", str(tmp_path / "curves.png")]) == 2
    message = only_error_line(capsys, "plot")
    assert f"'{progress}' line 3 " in message and "the file is damaged" in message
    resume = ["train", "--dataset", str(dataset), "--out", str(run), "--algo", "bc"]
    assert main([*resume, "--resume", "--steps", "12", "--no-progress"]) == 2
    assert f"'{progress}' line 3 " in only_error_line(capsys, "train")
