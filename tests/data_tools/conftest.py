"""Synthetic episodes and small dataset files for the data_tools tests (no environment needed).

Sizes: those of mcgd/Spread-v0, the env the files name: 3 agents, observations of 18, actions
of 2, states of 54 values.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from data_tools import DatasetWriter, write_dataset

AGENTS = ("agent_0", "agent_1", "agent_2")
SIZES = {"obs_dim": 18, "act_dim": 2, "state_dim": 54}
F32 = np.finfo(np.float32)
EDGE_VALUES = np.array(
    [0.0, -0.0, 1.0, -1.0, F32.max, F32.min, F32.tiny, F32.smallest_subnormal, 1e-30, -3.4e38],
    dtype=np.float32,
)
"""float32 values a lossy or reinterpreting store would change; written into every dataset."""


def _episodes(lengths, seed: int = 0, terminate_last: bool = False) -> dict:
    rng = np.random.default_rng(seed)
    lengths = np.asarray(lengths, dtype=np.int64)
    rows, count, n = int(lengths.sum()), len(lengths), len(AGENTS)
    observations = rng.normal(size=(rows, n, SIZES["obs_dim"])).astype(np.float32)
    observations.reshape(-1)[: EDGE_VALUES.size] = EDGE_VALUES
    ends = np.cumsum(lengths) - 1
    terminations = np.zeros(rows, dtype=bool)
    truncations = np.zeros(rows, dtype=bool)
    truncations[ends] = True
    if terminate_last:
        terminations[ends[-1]], truncations[ends[-1]] = True, False
    return {
        "lengths": lengths,
        "observations": observations,
        "actions": rng.uniform(-1, 1, size=(rows, n, SIZES["act_dim"])).astype(np.float32),
        "rewards": rng.normal(size=(rows, n)).astype(np.float32),
        "terminations": terminations,
        "truncations": truncations,
        "states": rng.normal(size=(rows, SIZES["state_dim"])).astype(np.float32),
        "final_observations": rng.normal(size=(count, n, SIZES["obs_dim"])).astype(np.float32),
        "final_states": rng.normal(size=(count, SIZES["state_dim"])).astype(np.float32),
        "attributes": {
            "speed": rng.uniform(0.3, 1.0, size=(rows, n)).astype(np.float32),
            "friction": np.full(rows, 0.4, dtype=np.float32),
        },
        "seeds": np.arange(100, 100 + count),
        "shift": {"dropout_agent": rng.integers(0, n, size=count)},
    }


def _writer_options(**overrides) -> dict:
    options = {
        "env_id": "mcgd/Spread-v0",
        "agents": AGENTS,
        "quality": "medium",
        "behavior_policy": {"name": "synthetic", "noise": 0.1},
        "seed": 7,
        "env_kwargs": {"shift": "none"},
        "ref_returns": (-10.0, 30.0),
        "created_by": "pytest",
    }
    return {**options, **overrides}


@pytest.fixture
def make_episodes() -> Callable[..., dict]:
    """``make_episodes(lengths, seed=0, terminate_last=False)``: the arguments of
    ``append_episodes`` for episodes of ``lengths`` steps, random values, the float32 edge
    values in the first observation entries, truncations at episode ends."""
    return _episodes


@pytest.fixture
def writer_options() -> Callable[..., dict]:
    """``writer_options(**overrides)``: metadata keyword arguments of ``write_dataset``."""
    return _writer_options


@pytest.fixture
def open_writer() -> Callable[..., DatasetWriter]:
    """``open_writer(path, **overrides)``: a writer for ``make_episodes`` batches."""

    def open_(path, **overrides) -> DatasetWriter:
        options = {
            **SIZES,
            "attribute_shapes": {"speed": (len(AGENTS),), "friction": ()},
            **_writer_options(),
            **overrides,
        }
        return DatasetWriter(path, **options)

    return open_


@pytest.fixture
def episodes() -> dict:
    """Four episodes of 6, 3, 1 and 10 steps (20 transitions); the last one terminates."""
    return _episodes([6, 3, 1, 10], terminate_last=True)


@pytest.fixture
def dataset_path(tmp_path, episodes):
    """A dataset file holding ``episodes``."""
    return write_dataset(tmp_path / "synthetic.h5", episodes, **_writer_options())
