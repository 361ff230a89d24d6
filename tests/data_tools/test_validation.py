"""Bad files: each problem raises its named error, from load() and from validate()."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

from data_tools import (
    CorruptDatasetError,
    DatasetError,
    EnvMismatchError,
    MissingKeyError,
    SchemaError,
    UnsupportedFormatVersionError,
    load,
    validate,
)


@pytest.fixture
def damaged(tmp_path, dataset_path):
    """``damaged(edit)``: a copy of the dataset file changed in place by ``edit(h5py.File)``."""

    def make(edit):
        copy = tmp_path / "damaged.h5"
        shutil.copy(dataset_path, copy)
        with h5py.File(copy, "r+") as file:
            edit(file)
        return copy

    return make


def replace_array(file: h5py.File, name: str, values: np.ndarray) -> None:
    del file[name]
    file.create_dataset(name, data=values)


def test_valid_file_passes_with_a_report(dataset_path):
    report = validate(dataset_path)
    assert (report.num_transitions, report.num_episodes) == (20, 4)
    assert (report.env_id, report.quality, report.format_version) == ("mcgd/Spread-v0", "medium", 2)
    assert report.file_bytes == dataset_path.stat().st_size
    assert "attributes/speed" in report.arrays and "observations" in report.arrays
    assert report.summary().startswith("mcgd/Spread-v0, medium: 20 transitions in 4 episodes")


def test_every_dataset_error_is_a_value_error():
    for error in (
        CorruptDatasetError,
        MissingKeyError,
        UnsupportedFormatVersionError,
        EnvMismatchError,
        SchemaError,
    ):
        assert issubclass(error, DatasetError) and issubclass(error, ValueError)


def test_truncated_file_is_corrupt(tmp_path, dataset_path):
    cut = tmp_path / "cut.h5"
    data = dataset_path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(CorruptDatasetError, match=r"'.*cut\.h5' is not a readable HDF5 file"):
        load(cut)
    with pytest.raises(CorruptDatasetError):
        validate(cut)


def test_random_bytes_are_corrupt(tmp_path):
    noise = tmp_path / "noise.h5"
    noise.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(CorruptDatasetError, match="truncated or corrupt"):
        load(noise)


def test_missing_file_is_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="No dataset file at"):
        load(tmp_path / "absent.h5")


@pytest.mark.parametrize("name", ["actions", "episodes/final_states", "terminations"])
def test_deleted_array_is_a_missing_key(damaged, name):
    path = damaged(lambda file: file.__delitem__(name))
    with pytest.raises(MissingKeyError, match=f"has no array '{name}'"):
        load(path)
    with pytest.raises(MissingKeyError):
        validate(path)


def test_deleted_attribute_is_a_missing_key(damaged):
    path = damaged(lambda file: file.attrs.__delitem__("quality"))
    with pytest.raises(MissingKeyError, match="has no file attribute 'quality'"):
        load(path)


def test_newer_format_version_is_unsupported(damaged):
    path = damaged(lambda file: file.attrs.__setitem__("format_version", 3))
    with pytest.raises(UnsupportedFormatVersionError) as caught:
        load(path, in_memory=False)
    assert str(caught.value) == (
        f"'{path}' has format_version 3; this reader supports 1, 2. Regenerate it with "
        "'mcgd data generate' or 'mcgd data import-omar'."
    )


def test_version_1_files_still_load(damaged):
    path = damaged(lambda file: file.attrs.__setitem__("format_version", 1))
    assert load(path).format_version == 1


def test_other_format_name_is_a_schema_error(damaged):
    path = damaged(lambda file: file.attrs.__setitem__("format", "d4rl"))
    with pytest.raises(SchemaError, match="has format 'd4rl', not 'mcgd-offline-marl'"):
        load(path)


def test_other_environment_is_a_mismatch(dataset_path):
    with pytest.raises(EnvMismatchError, match="holds data of 'mcgd/Spread-v0', not 'mcgd/Tag-v0'"):
        load(dataset_path, env_id="mcgd/Tag-v0")
    assert load(dataset_path, env_id="mcgd/Spread-v0").num_transitions == 20


def test_non_finite_observation_is_found_by_load_and_validate(damaged):
    def poison(file):
        file["observations"][13, 1, 2] = np.nan

    path = damaged(poison)
    with pytest.raises(
        SchemaError, match=r"NaN or inf in observations \(first at row 13, 1 rows\)"
    ):
        load(path)
    with pytest.raises(SchemaError, match=r"first at row 13"):
        validate(path)
    with load(path, in_memory=False) as lazy:  # on-disk loading leaves value checks to validate
        assert lazy.num_transitions == 20


def test_wrong_dtype_is_a_schema_error(damaged, episodes):
    path = damaged(lambda f: replace_array(f, "actions", episodes["actions"].astype(np.float64)))
    with pytest.raises(SchemaError, match="actions of dtype float64, expected float32"):
        load(path)


def test_wrong_length_is_a_schema_error(damaged, episodes):
    path = damaged(lambda f: replace_array(f, "states", episodes["states"][:19]))
    with pytest.raises(SchemaError, match=r"states of shape \(19, 54\), expected \(20, 54\)"):
        load(path)


def test_inconsistent_episode_starts_are_a_schema_error(damaged):
    path = damaged(lambda f: replace_array(f, "episodes/start", np.array([0, 6, 8, 10])))
    with pytest.raises(SchemaError, match="episode 2 starting at transition 8, expected 9"):
        validate(path)


def test_episodes_not_covering_the_transitions_are_a_schema_error(damaged):
    path = damaged(lambda f: replace_array(f, "episodes/length", np.array([6, 3, 1, 9])))
    with pytest.raises(SchemaError, match="episodes covering 19 transitions, but there are 20"):
        load(path)


def test_flag_inside_an_episode_is_a_schema_error(damaged):
    def flag(file):
        file["terminations"][3] = True

    with pytest.raises(SchemaError, match="termination or truncation at transition 3"):
        load(damaged(flag))


def test_missing_end_flag_is_a_schema_error(damaged):
    def unflag(file):
        file["terminations"][19] = False

    with pytest.raises(SchemaError, match="episode 3 ending at transition 19 with neither"):
        load(damaged(unflag))


def test_wrong_return_is_a_schema_error(damaged):
    def edit(file):
        file["episodes/return"][1] += 0.5

    with pytest.raises(SchemaError, match=r"episodes/return\[1\] = .* team_rewards of episode 1"):
        load(damaged(edit))


def test_count_attribute_disagreeing_with_arrays_is_a_schema_error(damaged):
    path = damaged(lambda file: file.attrs.__setitem__("num_transitions", 21))
    with pytest.raises(SchemaError, match="num_transitions = 21 but 20 stored"):
        load(path)


def test_agent_count_disagreeing_with_names_is_a_schema_error(damaged):
    path = damaged(lambda file: file.attrs.__setitem__("agents", '["a", "b"]'))
    with pytest.raises(SchemaError, match="observations for 3 agents but 2 agent names"):
        load(path)
