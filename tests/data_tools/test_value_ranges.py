"""Stored values and file attributes are checked against the format by the writer, the loader,
``validate`` and ``import-omar``: an action outside the action box [-1, 1] (1e30), a negative
attribute multiplier, a reset seed below -1, a done flag of 2.5 and attributes of the wrong type
(``agents`` "abc", a seed of 1.7) are refused, naming the array or attribute."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

import data_tools
from data_tools.exchange.omar import import_omar
from data_tools.file_format.errors import SchemaError

from .test_omar import omar_folder  # noqa: F401  (the fixture)


@pytest.mark.parametrize("value", [1e30, 1.5, -1.01])
def test_the_writer_refuses_an_action_outside_the_box(value, tmp_path, episodes, writer_options):
    episodes = dict(episodes)
    actions = np.array(episodes["actions"], copy=True)
    actions[3, 0, 0] = value
    episodes["actions"] = actions
    with pytest.raises(SchemaError, match=r"actions outside its range .* first at row 3"):
        data_tools.write_dataset(tmp_path / "bad.h5", episodes, **writer_options())
    assert not (tmp_path / "bad.h5").exists()


def edited_copy(dataset_path, tmp_path, name: str, row: int, value: float):
    path = tmp_path / "edited.h5"
    shutil.copy(dataset_path, path)
    with h5py.File(path, "a") as file:
        array = file[name][()]
        array.reshape(len(array), -1)[row, 0] = value
        file[name][...] = array
    return path


@pytest.mark.parametrize(
    ("name", "value", "wanted"),
    [("actions", 1e30, r"in \[-1, 1\]"), ("episodes/seed", -7, "at least -1")],
)
def test_the_loader_and_validate_refuse_values_outside_the_format(
    name, value, wanted, dataset_path, tmp_path
):
    path = edited_copy(dataset_path, tmp_path, name, 2, value)
    message = f"{name} outside its range \\(values must be {wanted}; first at row 2"
    with pytest.raises(SchemaError, match=message):
        data_tools.validate(path)
    with pytest.raises(SchemaError, match=message):
        data_tools.load(path)


def test_import_omar_refuses_a_done_flag_that_is_not_0_or_1(tmp_path, omar_folder):  # noqa: F811
    folder, _ = omar_folder
    dones = np.zeros((150, 1))
    dones[40] = 2.5
    np.save(folder / "dones_1.npy", dones)
    out = tmp_path / "spread.h5"
    with pytest.raises(SchemaError, match=r"dones_1.npy' holds 2.5 at transition 40"):
        import_omar(folder, out, env_id="mcgd/Spread-v0", quality="expert")
    assert not out.exists()


def test_import_omar_refuses_actions_of_1e30(tmp_path, omar_folder):  # noqa: F811
    folder, _ = omar_folder
    actions = np.load(folder / "acs_0.npy")
    actions[7, 1] = 1e30
    np.save(folder / "acs_0.npy", actions)
    with pytest.raises(SchemaError, match=r"actions outside its range"):
        import_omar(folder, tmp_path / "spread.h5", env_id="mcgd/Spread-v0", quality="expert")


@pytest.mark.parametrize(
    ("attribute", "value", "message"),
    [
        ("agents", '"abc"', "agents must be a list of names"),
        ("agents", "[1, 2, 3]", "agents must be a list of names"),
        ("seed", 1.7, "seed must be an integer of at least -1, got 1.7"),
        ("seed", -5, "seed must be an integer of at least -1, got -5"),
        ("num_episodes", "4", "num_episodes must be an integer"),
        ("ref_random_return", "low", "ref_random_return must be a finite number"),
        ("ref_expert_return", np.inf, "ref_expert_return must be a finite number"),
    ],
)
def test_file_attributes_are_checked_not_coerced(attribute, value, message, dataset_path, tmp_path):
    path = tmp_path / "edited.h5"
    shutil.copy(dataset_path, path)
    with h5py.File(path, "a") as file:
        file.attrs[attribute] = value
    with pytest.raises(SchemaError, match=f"has malformed attributes: {message}"):
        data_tools.load(path)
