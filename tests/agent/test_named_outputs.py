"""Every named output of ``mcgd eval``, ``mcgd reproduce`` and ``mcgd plot`` refuses to replace
an existing file without ``--overwrite``, and a picture's format is checked, both before any
work starts."""

from __future__ import annotations

import pytest

from mcgd_agent.commands.cli import main

EVAL = ["eval", "--policy", "random", "--env", "mcgd/Spread-v0", "--episodes", "1"]
EVAL += ["--seeds", "0", "--shift", "none", "--no-progress"]


def error_line(capsys, command: str) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mcgd {command}: error: ")
    return lines[0]


@pytest.mark.parametrize("option", ["--json", "--markdown", "--plot"])
def test_eval_refuses_an_existing_output_before_the_evaluation(option, tmp_path, capsys):
    existing = tmp_path / ("scores.png" if option == "--plot" else "scores.txt")
    existing.write_text("keep me")
    assert main([*EVAL, option, str(existing)]) == 2
    line = error_line(capsys, "eval")
    assert f"'{existing}' already exists" in line and "--overwrite" in line
    assert existing.read_text() == "keep me"
    assert main([*EVAL, option, str(existing), "--overwrite"]) == 0
    assert existing.read_bytes() != b"keep me"


def test_eval_refuses_a_plot_with_no_picture_suffix_before_the_evaluation(tmp_path, capsys):
    assert main([*EVAL, "--plot", str(tmp_path / "scores.xyz")]) == 2
    assert "is no picture file; end it in one of .png" in error_line(capsys, "eval")
    assert list(tmp_path.iterdir()) == []


def test_reproduce_refuses_an_existing_report(tmp_path, capsys):
    report = tmp_path / "results.md"
    report.write_text("keep me")
    arguments = ["reproduce", "--out", str(tmp_path / "out"), "--report", str(report)]
    assert main([*arguments, "--no-progress"]) == 2
    assert f"'{report}' already exists" in error_line(capsys, "reproduce")
    assert not (tmp_path / "out").exists() and report.read_text() == "keep me"


@pytest.mark.parametrize("command", ["trajectories", "curves"])
def test_plot_refuses_an_existing_picture_and_a_wrong_suffix(command, tmp_path, capsys):
    existing = tmp_path / "picture.png"
    existing.write_text("keep me")
    source = ["--policy", "expert", "--env", "mcgd/Spread-v0"]
    if command == "curves":
        source = [str(tmp_path)]
    assert main(["plot", command, *source, "-o", str(existing)]) == 2
    assert "already exists" in error_line(capsys, "plot")
    assert main(["plot", command, *source, "-o", str(tmp_path / "picture.txt")]) == 2
    assert "is no picture file" in error_line(capsys, "plot")
    assert existing.read_text() == "keep me"
