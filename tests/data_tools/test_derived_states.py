"""States equal to the concatenated observations (the MPE convention) are not stored twice."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from data_tools import SchemaError, load, validate, write_dataset


def with_observation_states(batch: dict) -> dict:
    """``batch`` with states set to its observations laid end to end (state_dim 54)."""
    rows, count = len(batch["observations"]), len(batch["lengths"])
    return {
        **batch,
        "states": batch["observations"].reshape(rows, -1),
        "final_states": batch["final_observations"].reshape(count, -1),
    }


@pytest.fixture
def mpe_like(make_episodes):
    return with_observation_states(make_episodes([5, 4, 6], seed=9))


def test_observation_states_are_read_back_without_being_stored(tmp_path, mpe_like, writer_options):
    path = write_dataset(tmp_path / "mpe.h5", mpe_like, **writer_options())
    with h5py.File(path, "r") as file:
        assert "states" not in file and "final_states" not in file["episodes"]
        assert file.attrs["states_are_observations"] == 1
    dataset = load(path)
    assert dataset.state_dim == 54
    assert np.array_equal(dataset.states, mpe_like["states"])
    assert np.array_equal(dataset.next_states[4], mpe_like["final_states"][0])
    assert np.array_equal(dataset.next_states[:4], mpe_like["states"][1:5])
    with load(path, in_memory=False) as disk:
        rows = np.array([14, 0, 4, 5])
        for key in ("states", "next_states"):
            assert np.array_equal(disk.gather(rows, [key])[key], dataset.gather(rows)[key])
    checked = validate(path).arrays
    assert "states" not in checked and {"observations", "attributes/speed"} <= set(checked)


def test_skipping_states_makes_the_file_smaller(tmp_path, make_episodes, writer_options):
    batch = with_observation_states(make_episodes([25] * 40, seed=1))
    derived = write_dataset(tmp_path / "derived.h5", batch, **writer_options())
    perturbed = {**batch, "states": batch["states"] + np.float32(1.0)}
    stored = write_dataset(tmp_path / "stored.h5", perturbed, **writer_options())
    assert derived.stat().st_size < 0.75 * stored.stat().st_size


def test_a_later_batch_with_other_states_stores_every_state(tmp_path, make_episodes, open_writer):
    first = with_observation_states(make_episodes([5, 4], seed=1))
    second = make_episodes([3, 6], seed=2)
    second["states"] = np.zeros((9, 54), np.float32)
    second["final_states"] = np.ones((2, 54), np.float32)
    with open_writer(tmp_path / "mixed.h5") as writer:
        writer.append_episodes(**first)
        writer.append_episodes(**second)
    dataset = load(tmp_path / "mixed.h5")
    assert not dataset.layout.states_are_observations
    assert np.array_equal(dataset.states, np.concatenate([first["states"], second["states"]]))
    expected_finals = np.concatenate([first["final_states"], second["final_states"]])
    assert np.array_equal(dataset.episodes.final_states, expected_finals)


def test_negative_zero_in_states_is_not_taken_for_a_positive_observation(
    tmp_path, mpe_like, writer_options
):
    observations = mpe_like["observations"].copy()
    observations[0, 0, 0] = 0.0
    states = observations.reshape(15, -1).copy()
    states[0, 0] = -0.0  # equal as numbers, different bits
    batch = {**mpe_like, "observations": observations, "states": states}
    dataset = load(write_dataset(tmp_path / "zero.h5", batch, **writer_options()))
    assert not dataset.layout.states_are_observations
    assert np.signbit(dataset.states[0, 0])


def test_stored_states_in_a_derived_file_are_a_schema_error(tmp_path, mpe_like, writer_options):
    path = write_dataset(tmp_path / "mpe.h5", mpe_like, **writer_options())
    with h5py.File(path, "r+") as file:
        file.create_dataset("states", data=mpe_like["states"])
    with pytest.raises(SchemaError, match="stored states although .* states_are_observations is 1"):
        load(path)
