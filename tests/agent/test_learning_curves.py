"""``mcgd plot curves``: learning curves read from runs' ``progress.jsonl``, seeds of a method
averaged."""

import json

import numpy as np
import pytest

from mcgd_agent.commands.cli import main
from mcgd_agent.pictures.learning_curves import mean_curve, method_name, read_curves


def write_run(folder, evaluations):
    """A run folder whose log holds training lines and ``{step: return}`` evaluations."""
    folder.mkdir(parents=True)
    records = []
    for step, value in evaluations.items():
        records.append({"step": step, "kind": "train", "critic_loss": 1.0})
        records.append({"step": step, "kind": "eval", "return_mean": value, "return_std": 0.0})
    (folder / "progress.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return folder


def test_seeds_of_a_method_average_at_the_steps_they_share(tmp_path):
    runs = [
        write_run(tmp_path / "mcgd-seed0", {500: 100.0, 1000: 200.0, 1500: 300.0}),
        write_run(tmp_path / "mcgd-seed1", {500: 120.0, 1000: 260.0}),
        write_run(tmp_path / "bc-seed0", {500: 50.0}),
    ]
    curves = read_curves(runs)
    assert list(curves) == ["mcgd", "bc"]
    steps, mean, std = mean_curve(curves["mcgd"])
    np.testing.assert_array_equal(steps, [500, 1000])
    np.testing.assert_allclose(mean, [110.0, 230.0])
    np.testing.assert_allclose(std, [10.0, 30.0])
    assert method_name(tmp_path / "my-run") == "my-run"


def test_the_command_writes_a_picture(tmp_path, capsys):
    runs = [write_run(tmp_path / f"bc-seed{seed}", {10: 1.0 + seed, 20: 2.0}) for seed in (0, 1)]
    out = tmp_path / "curves.png"
    assert main(["plot", "curves", *map(str, runs), "--title", "t", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capsys.readouterr().out.strip() == f"mcgd plot: wrote {out}"


@pytest.mark.parametrize(
    ("evaluations", "message"),
    [(None, "has no progress.jsonl"), ({}, "logged no evaluations; train it with '--eval-every")],
)
def test_a_run_without_evaluations_is_one_line_naming_the_fix(
    tmp_path, capsys, evaluations, message
):
    run = tmp_path / "run"
    if evaluations is None:
        run.mkdir()
    else:
        write_run(run, evaluations)
    out = tmp_path / "c.png"
    assert main(["plot", "curves", str(run), "-o", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and not out.exists()


def test_a_logged_diagnostic_is_drawn_from_the_train_lines(tmp_path, capsys):
    run = tmp_path / "omar-seed0"
    run.mkdir()
    records = [
        {"step": 100, "kind": "train", "q_gap": 2.5},
        {"step": 100, "kind": "eval", "return_mean": 7.0, "return_std": 0.0},
        {"step": 200, "kind": "train", "q_gap": -1.0},
    ]
    (run / "progress.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    (curve,) = read_curves([run], metric="q_gap")["omar"]
    np.testing.assert_array_equal(curve.steps, [100, 200])
    np.testing.assert_array_equal(curve.returns, [2.5, -1.0])
    out = tmp_path / "gap.png"
    assert main(["plot", "curves", str(run), "--metric", "q_gap", "-o", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    unknown = ["--metric", "q_bias", "-o", str(out), "--overwrite"]
    assert main(["plot", "curves", str(run), *unknown]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("logged no 'q_bias'; its train lines hold q_gap.")
