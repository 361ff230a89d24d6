import json

import pytest

from mcgd_agent.base.checkpoint import load_checkpoint
from mcgd_agent.commands.cli import main

from .agent_testing import write_scripted_spread

TINY_OPTIONS = [
    "--batch-size", "16", "--eval-every", "0", "--log-every", "2", "--hidden-dim", "16",
    "--num-heads", "2", "--critic-hidden-dim", "16", "--diffusion-steps", "25",
    "--sampling-steps", "3", "--target-sampling-steps", "2", "--num-candidates", "4",
]  # fmt: skip


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 10, seed=0)


@pytest.fixture(scope="module")
def run_dir(dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "tiny"
    arguments = ["train", "--dataset", str(dataset), "--algo", "mcgd", "--steps", "4"]
    assert main([*arguments, "--seed", "3", "--out", str(out), "--no-progress", *TINY_OPTIONS]) == 0
    return out


def one_error_line(capsys, command):
    error = capsys.readouterr().err.strip()
    assert "\n" not in error
    assert error.startswith(f"mcgd {command}: error: ")
    return error


def test_train_writes_a_run_with_the_given_options(run_dir):
    checkpoint = load_checkpoint(run_dir)
    assert checkpoint["step"] == 4
    assert checkpoint["train_config"]["seed"] == 3
    assert checkpoint["algo_config"]["hidden_dim"] == 16
    assert json.loads((run_dir / "config.json").read_text())["sampling_steps"] == 3


def test_train_into_an_existing_run_needs_resume(dataset, run_dir, capsys):
    arguments = ["train", "--dataset", str(dataset), "--out", str(run_dir), "--no-progress"]
    assert main(arguments) == 2
    assert "--resume" in one_error_line(capsys, "train")


def test_resume_may_raise_the_steps_but_not_change_other_options(dataset, run_dir, capsys):
    arguments = ["train", "--dataset", str(dataset), "--out", str(run_dir), "--resume"]
    assert main([*arguments, "--no-progress", "--hidden-dim", "32"]) == 2
    assert "hidden_dim (16 -> 32)" in one_error_line(capsys, "train")
    assert main([*arguments, "--no-progress", "--steps", "6"]) == 0
    assert load_checkpoint(run_dir)["step"] == 6


def test_a_config_file_sets_fields_and_the_command_line_wins(dataset, tmp_path):
    config = tmp_path / "config.json"
    config.write_text(json.dumps({"algo": "mcgd", "q_weight": 2.5, "hidden_dim": 32}))
    out = tmp_path / "run"
    arguments = ["train", "--dataset", str(dataset), "--out", str(out), "--config", str(config)]
    assert main([*arguments, "--steps", "1", "--no-progress", *TINY_OPTIONS]) == 0
    stored = load_checkpoint(out)["algo_config"]
    assert stored["q_weight"] == 2.5 and stored["hidden_dim"] == 16


def test_a_config_file_with_an_unknown_field_is_one_error_line(dataset, tmp_path, capsys):
    config = tmp_path / "config.json"
    config.write_text(json.dumps({"q_wieght": 2.5}))
    arguments = ["train", "--dataset", str(dataset), "--out", str(tmp_path / "run")]
    assert main([*arguments, "--config", str(config)]) == 2
    assert "unknown config field(s) ['q_wieght']" in one_error_line(capsys, "train")


def test_train_help_names_the_algorithms_of_each_option_and_their_defaults():
    from mcgd_agent.commands.train_eval import _algorithm_default_notes

    notes = _algorithm_default_notes()
    assert notes["q_weight"].startswith(
        "default: 0.1 (mcgd), 1.0 (diffusion-ql); mcgd on mpe/medium data: 10.0;"
    )
    assert "mcgd on mamujoco/poor data: 10.0" in notes["q_weight"]
    assert notes["diffusion_steps"] == "mcgd, diffusion-ql; default: 5"
    assert notes["cql_alpha"].startswith("omar; default: 1.0; omar on mamujoco/good data: 5.0;")
    assert "diffusion-ql on mamujoco/medium-replay data: 2.0" in notes["grad_clip"]
    assert notes["gamma"] == (
        "mcgd, matd3bc, omar, diffusion-ql; default: 0.99; omar on mpe data: 0.95"
    )
    assert notes["actor_lr"] == "bc, matd3bc, omar; default: 0.0003; omar on mpe data: 0.01"
