"""Every float of every config is finite, and the sizes that allocate memory or threads have
upper bounds: a config that could only train NaN weights or crash is refused when it is built,
in one line naming the field."""

from __future__ import annotations

import dataclasses
import math

import pytest

from data_tools.behavior.config import MATD3Config
from data_tools.common.config_checks import MAX_THREADS, MAX_WIDTH
from mcgd_agent.commands.cli import main
from mcgd_agent.training.algorithms import ALGORITHMS
from mcgd_agent.training.config import TrainConfig

CONFIG_CLASSES = [entry.config_class for entry in ALGORITHMS.values()] + [MATD3Config]


def float_fields(config_class) -> list[str]:
    config = config_class()
    return [
        f.name for f in dataclasses.fields(config) if isinstance(getattr(config, f.name), float)
    ]


@pytest.mark.parametrize(
    ("config_class", "name"),
    [(cls, name) for cls in CONFIG_CLASSES for name in float_fields(cls)],
    ids=lambda value: getattr(value, "__name__", value),
)
@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_no_float_field_takes_inf_or_nan(config_class, name, value):
    with pytest.raises(ValueError, match=f"{name} must be a finite number"):
        config_class(**{name: value})


@pytest.mark.parametrize("config_class", CONFIG_CLASSES, ids=lambda cls: cls.__name__)
def test_widths_are_bounded(config_class):
    widths = [f.name for f in dataclasses.fields(config_class) if f.name.endswith("hidden_dim")]
    assert widths
    for name in widths:
        with pytest.raises(ValueError, match=f"{name} must be at most {MAX_WIDTH:,}"):
            config_class(**{name: MAX_WIDTH + 1})


def test_torch_threads_are_bounded():
    with pytest.raises(ValueError, match=f"torch_threads must be in 1..{MAX_THREADS}"):
        TrainConfig(torch_threads=100_000)
    with pytest.raises(ValueError, match=f"torch_threads must be at most {MAX_THREADS}"):
        MATD3Config(torch_threads=100_000)


def test_eval_refuses_too_many_threads_in_one_line(capsys):
    arguments = ["eval", "--policy", "random", "--env", "mcgd/Spread-v0", "--episodes", "1"]
    assert main([*arguments, "--torch-threads", "100000"]) == 2
    error = capsys.readouterr().err.strip()
    assert error == f"mcgd eval: error: --torch-threads must be at most {MAX_THREADS}, got 100000."
