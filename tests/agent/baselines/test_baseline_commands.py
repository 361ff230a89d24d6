"""Every baseline end to end: ``mcgd train --algo NAME`` into a run directory, then
``mcgd eval --policy DIR``."""

import dataclasses
import json
import math

import pytest

from mcgd_agent.base.checkpoint import load_checkpoint
from mcgd_agent.commands.cli import main
from mcgd_agent.training.algorithms import algorithm
from mcgd_agent.training.config import TrainConfig

from ..agent_testing import write_scripted_spread
from .baseline_testing import BASELINES

TINY_VALUES = {
    "batch_size": 16, "eval_every": 0, "log_every": 10, "actor_hidden_dim": 16,
    "critic_hidden_dim": 16, "denoiser_hidden_dim": 16, "action_samples": 4,
}  # fmt: skip
"""Small networks for every baseline."""


def tiny_options(algo: str) -> list[str]:
    """The options of :data:`TINY_VALUES` that the training loop or ``algo`` reads (an option
    the algorithm does not read is an error)."""
    configs = (TrainConfig, algorithm(algo).config_class)
    read = {field.name for config in configs for field in dataclasses.fields(config)}
    return [
        text
        for name, value in TINY_VALUES.items()
        if name in read
        for text in (f"--{name.replace('_', '-')}", str(value))
    ]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 10, seed=0)


@pytest.mark.parametrize("algo", BASELINES)
def test_train_then_eval_through_the_command(dataset, tmp_path, algo):
    run_dir = tmp_path / algo
    train = ["train", "--dataset", str(dataset), "--algo", algo, "--steps", "30", "--seed", "1"]
    assert main([*train, "--out", str(run_dir), "--no-progress", *tiny_options(algo)]) == 0
    checkpoint = load_checkpoint(run_dir)
    assert (checkpoint["algo"], checkpoint["step"]) == (algo, 30)
    config = json.loads((run_dir / "config.json").read_text())
    widths = [value for name, value in config.items() if name.endswith("hidden_dim")]
    assert widths and set(widths) == {16}
    out = tmp_path / "eval.json"
    arguments = ["eval", "--policy", str(run_dir), "--episodes", "2", "--seeds", "0,1"]
    assert main([*arguments, "--shift", "none", "--json", str(out)]) == 0
    scores = json.loads(out.read_text())["none"]
    assert len(scores["per_seed"]) == 2
    assert all(math.isfinite(score) and 0 < score < 1000 for score in scores["per_seed"])


def test_the_train_command_offers_every_baseline_and_its_options(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--help"])
    assert exit_info.value.code == 0
    help_text = capsys.readouterr().out
    for algo in BASELINES:
        assert algo in help_text
    for option in ("--td3-bc-alpha", "--cql-alpha", "--cem-sigma", "--action-samples"):
        assert option in help_text


def test_an_unusable_option_value_is_one_error_line(dataset, tmp_path, capsys):
    train = ["train", "--dataset", str(dataset), "--algo", "omar", "--out", str(tmp_path)]
    assert main([*train, "--cem-elites", "1"]) == 2
    error = capsys.readouterr().err.strip()
    assert error == (
        "mcgd train: error: cem_elites must be in 2..cem_samples (10) to refit a std, got 1."
    )


def test_omar_on_particle_data_trains_with_its_authors_settings_unless_an_option_says_otherwise(
    dataset, tmp_path
):
    from mcgd_agent.baselines.config import OMAR_MPE_SETTINGS

    train = ["train", "--dataset", str(dataset), "--algo", "omar", "--steps", "1", "--no-progress"]
    assert main([*train, "--out", str(tmp_path / "defaults"), "--batch-size", "16"]) == 0
    stored = load_checkpoint(tmp_path / "defaults")["algo_config"]
    assert {name: stored[name] for name in OMAR_MPE_SETTINGS} == dict(OMAR_MPE_SETTINGS)
    options = ["--batch-size", "16", "--actor-lr", "0.002", "--critic-hidden-dim", "32"]
    assert main([*train, "--out", str(tmp_path / "changed"), *options]) == 0
    stored = load_checkpoint(tmp_path / "changed")["algo_config"]
    assert (stored["actor_lr"], stored["critic_hidden_dim"]) == (0.002, 32)
    assert (stored["critic_lr"], stored["actor_hidden_dim"], stored["gamma"]) == (0.01, 64, 0.95)
