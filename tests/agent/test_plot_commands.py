"""`mcgd plot trajectories` and `mcgd plot graph`: the pictures they write, and one error line for
every bad input."""

import dataclasses
import json
import shutil
import struct

import pytest
import torch

from mcgd_agent.base.checkpoint import load_checkpoint, save_checkpoint
from mcgd_agent.commands.cli import main
from mcgd_agent.training.trainer import Trainer
from mcgd_envs.robustness import evaluate_severities

from ..envs.test_evaluation import LandmarkSeeker, Zeros
from .agent_testing import TINY, TINY_TRAIN, write_scripted_spread

SPREAD = ["--env", "mcgd/Spread-v0"]
TRAJECTORIES_SIZE = (1386, 484)
"""Three panels of 4.2 x 4.4 inches at 110 dpi."""


@pytest.fixture(scope="module")
def mcgd_run(tmp_path_factory):
    torch.set_num_threads(1)
    dataset = write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 6, seed=1)
    out = tmp_path_factory.mktemp("runs") / "mcgd"
    loop = dataclasses.replace(TINY_TRAIN, steps=2)
    Trainer(dataset, out, "mcgd", loop, TINY).train(progress=False)
    return out


def png_size(path):
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", header[16:24])


def plot_error(capsys) -> str:
    """The only stderr line, which must be a ``mcgd plot`` error."""
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mcgd plot: error: ")
    return lines[0]


def test_trajectories_of_a_run_are_the_same_picture_for_the_same_seed(mcgd_run, tmp_path):
    pictures = [tmp_path / "first.png", tmp_path / "again.png"]
    for path in pictures:
        assert main(["plot", "trajectories", "--policy", str(mcgd_run), "-o", str(path)]) == 0
    assert png_size(pictures[0]) == TRAJECTORIES_SIZE
    assert pictures[0].read_bytes() == pictures[1].read_bytes()
    assert sorted(item.name for item in tmp_path.iterdir()) == ["again.png", "first.png"]


@pytest.mark.parametrize("policy", ["random", "expert", "mcgd_envs.policies:RandomPolicy"])
def test_trajectories_of_every_kind_of_policy_spec(policy, tmp_path):
    out = tmp_path / "shifts.png"
    arguments = ["plot", "trajectories", "--policy", policy, *SPREAD, "--seed", "3", "-o", str(out)]
    assert main([*arguments, "--dropout-agent", "agent_1", "--dropout-step", "8"]) == 0
    assert png_size(out) == TRAJECTORIES_SIZE


def test_trajectories_of_a_mujoco_task_is_one_error_line(tmp_path, capsys):
    out = tmp_path / "shifts.png"
    arguments = ["plot", "trajectories", "--policy", "good", "--env", "mcgd/HalfCheetah-2x3-v0"]
    assert main([*arguments, "-o", str(out)]) == 2
    assert "drawn for MPE tasks" in plot_error(capsys) and not out.exists()


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--policy", "good", *SPREAD], "its shipped levels are ['expert', 'medium']"),
        (["--policy", "expert"], "needs --env"),
        (["--policy", "no/such/run", *SPREAD], "does not exist as a run directory"),
    ],
)
def test_trajectories_of_a_bad_policy_is_one_error_line(arguments, message, tmp_path, capsys):
    assert main(["plot", "trajectories", *arguments, "-o", str(tmp_path / "x.png")]) == 2
    assert message in plot_error(capsys)


@pytest.mark.parametrize("command", ["trajectories", "graph"])
def test_a_picture_into_a_missing_folder_is_one_error_line(command, mcgd_run, tmp_path, capsys):
    out = tmp_path / "missing" / "picture.png"
    assert main(["plot", command, "--policy", str(mcgd_run), "-o", str(out)]) == 2
    assert "the folder of --out" in plot_error(capsys)


def test_graph_of_a_run_draws_the_chosen_steps_in_two_rows(mcgd_run, tmp_path):
    out = tmp_path / "graph.png"
    arguments = ["plot", "graph", "--policy", str(mcgd_run), "--shift", "dropout", "--panels", "4"]
    assert main([*arguments, "--dropout-agent", "agent_0", "-o", str(out)]) == 0
    assert png_size(out) == (1056, 583)  # 4 panels of 2.4 inches, 2 rows + a title, at 110 dpi


def test_graph_of_a_run_that_is_not_mcgd_is_one_error_line(mcgd_run, tmp_path, capsys):
    other = tmp_path / "bc-run"
    shutil.copytree(mcgd_run, other)
    checkpoint = load_checkpoint(other)
    save_checkpoint(other, {**checkpoint, "algo": "bc"})
    assert main(["plot", "graph", "--policy", str(other), "-o", str(tmp_path / "g.png")]) == 2
    assert "holds a 'bc' run; coordination graphs exist only for MCGD runs" in plot_error(capsys)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--panels", "0"], "--panels must be at least 1"),
        (["--dropout-step", "4"], "apply to --shift dropout"),
        (["--env", "mcgd/Tag-v0"], "evaluate it in a matching environment"),
    ],
)
def test_graph_with_bad_options_is_one_error_line(arguments, message, mcgd_run, tmp_path, capsys):
    out = tmp_path / "graph.png"
    assert main(["plot", "graph", "--policy", str(mcgd_run), *arguments, "-o", str(out)]) == 2
    assert message in plot_error(capsys) and not out.exists()


def test_graph_of_a_missing_run_is_one_error_line(tmp_path, capsys):
    missing = tmp_path / "nothing"
    assert main(["plot", "graph", "--policy", str(missing), "-o", str(tmp_path / "g.png")]) == 2
    assert "does not exist" in plot_error(capsys)


def test_plot_robustness_compares_policies_from_their_eval_files(tmp_path, capsys):
    files = []
    for name, policy, grid in [("seeker", LandmarkSeeker(), [1]), ("zeros", Zeros(), [1])]:
        results = evaluate_severities(
            "mcgd/Spread-v0", policy, grid, episodes=2, seeds=[0, 1], policy_name=name
        )
        files.append(tmp_path / f"{name}.json")
        files[-1].write_text(json.dumps(results))
    picture, report = tmp_path / "cmp.png", tmp_path / "cmp.md"
    arguments = ["plot", "robustness", *map(str, files), "-o", str(picture)]
    assert main([*arguments, "--markdown", str(report)]) == 0
    assert picture.read_bytes()[:4] == b"\x89PNG"
    text = report.read_text()
    assert "| seeker |" in text and "| zeros |" in text
    assert "P(seeker more robust than zeros) = " in text
    assert "mcgd plot: wrote" in capsys.readouterr().out

    other = evaluate_severities("mcgd/Spread-v0", Zeros(), [2], episodes=1, seeds=[0])
    files.append(tmp_path / "other.json")
    files[-1].write_text(json.dumps(other))
    overwrite = ["--overwrite"]
    assert main(["plot", "robustness", *map(str, files), "-o", str(picture), *overwrite]) == 2
    assert "compare curves of one task, grid and set of shifts" in capsys.readouterr().err
