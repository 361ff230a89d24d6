"""Minari: ``DataCollector`` records the joint view, and ``mcgd data export --format minari``
writes a dataset file as a Minari dataset whose returns, shift and environment are the file's."""

import os
import sys
import warnings
from pathlib import Path

import gymnasium
import h5py
import numpy as np
import pytest

import data_tools
import mcgd_envs
from data_tools.exchange import minari_export
from data_tools.generation.generate import generate
from mcgd_agent.commands.cli import main
from mcgd_envs.info_formats import SHIFT_NAMES
from mcgd_envs.wrappers import ShiftWrapper

minari = pytest.importorskip(
    "minari", reason="Minari is not installed: pip install -e '.[minari]' in the checkout"
)

pytestmark = pytest.mark.filterwarnings("ignore:.*is set to None:UserWarning")


@pytest.fixture(autouse=True)
def datasets_root(tmp_path, monkeypatch) -> Path:
    """Every test's Minari datasets live in its own temporary folder."""
    root = tmp_path / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", os.fspath(root))
    return root


@pytest.fixture(scope="module")
def spread_file(tmp_path_factory) -> Path:
    """5 expert Spread episodes, as ``mcgd data generate mcgd/Spread-v0 --quality expert
    --episodes 5`` writes them."""
    path = tmp_path_factory.mktemp("files") / "spread.h5"
    return generate("mcgd/Spread-v0", "expert", 5, 0, path, progress=False)


@pytest.fixture(scope="module")
def spread_dropout_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("files") / "spread-dropout.h5"
    return generate("mcgd/Spread-v0", "medium", 4, 10, path, shift="dropout", progress=False)


def _returns(dataset) -> np.ndarray:
    return np.array([episode.rewards.sum() for episode in dataset.iterate_episodes()])


def _seeds(dataset) -> list[int]:
    metadata = dataset.storage.get_episode_metadata(range(dataset.total_episodes))
    return [episode["seed"] for episode in metadata]


def _collect(env_id: str, info_format: str, steps: int):
    """One episode (at most ``steps`` steps) of random actions recorded by a DataCollector."""
    env = minari.DataCollector(gymnasium.make(env_id, info_format=info_format), record_infos=True)
    env.reset(seed=3)
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    dataset_id = env_id.split("/")[1].lower() + f"-{info_format}-v0"
    return env.create_dataset(dataset_id, algorithm_name="random")


# ------------------------------------------------------------------------ DataCollector


@pytest.mark.parametrize("env_id", mcgd_envs.registered_ids())
def test_data_collector_records_flat_infos_of_every_id(env_id):
    dataset = _collect(env_id, "flat", steps=10)
    (episode,) = dataset.iterate_episodes()
    steps = len(episode.rewards)
    agent = dataset.recover_environment().unwrapped.agent_names[0]
    infos = episode.infos["agents"][agent]  # Minari reads "shift/x" back as ["shift"]["x"]
    name_index = infos["shift"]["name_index"]
    assert name_index.shape == (steps + 1,)
    shift = mcgd_envs.spec(env_id).kwargs.get("shift", "none")
    np.testing.assert_array_equal(name_index, SHIFT_NAMES.index(shift))
    np.testing.assert_array_equal(episode.infos["rewards"][agent][0], 0.0)
    assert episode.observations[agent].shape[0] == steps + 1


@pytest.mark.parametrize("env_id", ["mcgd/Spread-v0", "mcgd/Tag-Dropout-v0"])
def test_data_collector_records_nested_infos_of_unshifted_and_dropout_ids(env_id):
    dataset = _collect(env_id, "nested", steps=30)
    (episode,) = dataset.iterate_episodes()
    assert len(episode.rewards) == 25
    agent = next(iter(episode.infos["agents"]))
    assert episode.infos["agents"][agent]["attributes"]["speed"].shape == (26, 3)
    if "shift" in episode.infos["agents"][agent]:  # strings come back as bytes
        dropped = episode.infos["agents"][agent]["shift"]["dropout_agent"]
        assert dropped[0].decode().startswith("predator_")


# ------------------------------------------------------------------------------ export


def test_exported_returns_equal_the_files_episode_returns(spread_file):
    minari_export.export_minari(spread_file, "mcgd/spread-expert-v0")
    dataset = minari.load_dataset("mcgd/spread-expert-v0")
    source = data_tools.load(spread_file)
    assert dataset.total_episodes == 5 and dataset.total_steps == 125
    np.testing.assert_allclose(_returns(dataset), source.episode_returns, rtol=1e-12, atol=0)
    assert _seeds(dataset) == source.episodes.seed.tolist()
    assert dataset.spec.env_spec.kwargs == {"env_id": "mcgd/Spread-v0"}


def test_exported_episodes_replay_in_the_recovered_environment(spread_file):
    minari_export.export_minari(spread_file, "spread-expert-v0")
    dataset = minari.load_dataset("spread-expert-v0")
    env = dataset.recover_environment()
    assert env.observation_space == dataset.observation_space
    assert env.action_space == dataset.action_space
    for episode, seed in zip(dataset.iterate_episodes(), _seeds(dataset)):
        observation, _ = env.reset(seed=seed)
        rewards = []
        for step, action in enumerate(episode.actions):
            for agent, value in observation.items():
                np.testing.assert_array_equal(value, episode.observations[agent][step])
            observation, reward, *_ = env.step(action)
            rewards.append(reward)
        np.testing.assert_allclose(rewards, episode.rewards, rtol=1e-5, atol=1e-5)


def test_the_shift_is_recovered_and_rides_along_in_the_infos(spread_dropout_file):
    minari_export.export_minari(spread_dropout_file, "spread-dropout-v0")
    dataset = minari.load_dataset("spread-dropout-v0")
    env = dataset.recover_environment()
    assert env.spec.kwargs["shift"] == "dropout"
    assert isinstance(env.unwrapped.parallel.env, ShiftWrapper)  # under the flat infos
    stored = data_tools.load(spread_dropout_file).episodes.shift
    for index, (episode, seed) in enumerate(zip(dataset.iterate_episodes(), _seeds(dataset))):
        recorded = episode.infos["shift"]["dropout_agent_index"]
        np.testing.assert_array_equal(recorded, stored["dropout_agent_index"][index])
        assert recorded.shape == (len(episode.rewards) + 1,)
        _, info = env.reset(seed=seed)
        assert info["agents"]["agent_0"]["shift/dropout_agent_index"] == recorded[0]
        np.testing.assert_allclose(  # the file keeps float32 attributes
            episode.infos["attributes"]["speed"][0],
            info["agents"]["agent_0"]["attributes/speed"],
            rtol=1e-6,
        )
        assert episode.infos["attributes"]["speed"][0, recorded[0]] == 0.0


def test_infos_hold_the_per_agent_rewards_and_states(spread_file):
    minari_export.export_minari(spread_file, "spread-expert-v0")
    episode = next(minari.load_dataset("spread-expert-v0").iterate_episodes())
    source = data_tools.load(spread_file)
    np.testing.assert_array_equal(episode.infos["rewards"]["agent_1"][0], 0.0)
    np.testing.assert_array_equal(episode.infos["rewards"]["agent_1"][1:], source.rewards[:25, 1])
    np.testing.assert_array_equal(episode.infos["state"][:25], source.states[:25])
    np.testing.assert_array_equal(episode.infos["state"][25], source.episodes.final_states[0])


def test_episodes_written_in_several_batches_are_all_there(spread_file, monkeypatch):
    monkeypatch.setattr(minari_export, "EPISODES_PER_WRITE", 2)
    minari_export.export_minari(spread_file, "spread-expert-v0")
    dataset = minari.load_dataset("spread-expert-v0")
    assert dataset.total_episodes == 5
    np.testing.assert_allclose(
        _returns(dataset), data_tools.load(spread_file).episode_returns, rtol=1e-12
    )


def test_a_mujoco_dropout_file_exports_with_its_joint_shift(tmp_path):
    path = generate(
        "mcgd/HalfCheetah-2x3-v0", "poor", 2, 0, tmp_path / "hc.h5", shift="dropout", progress=False
    )
    minari_export.export_minari(path, "halfcheetah-dropout-v0")
    dataset = minari.load_dataset("halfcheetah-dropout-v0")
    source = data_tools.load(path)
    np.testing.assert_allclose(_returns(dataset), source.episode_returns, rtol=1e-12)
    env = dataset.recover_environment()
    for index, (episode, seed) in enumerate(zip(dataset.iterate_episodes(), _seeds(dataset))):
        joint = episode.infos["shift"]["dropout_joint_index"][0]
        assert joint == source.episodes.shift["dropout_joint_index"][index]
        observation, info = env.reset(seed=seed)
        flat = info["agents"]["agent_0"]
        assert flat["shift/dropout_joint_index"] == joint
        assert flat["shift/dropout_joints"].sum() == 1
        assert flat["shift/dropout_joints"][flat["shift/dropout_agent_index"], joint]
        for step, action in enumerate(episode.actions[:100]):
            for agent, value in observation.items():  # the file keeps float32 observations
                np.testing.assert_allclose(value, episode.observations[agent][step], atol=1e-5)
            observation, *_ = env.step(action)


# ------------------------------------------------------------------------------ errors


def test_an_existing_dataset_is_refused_unless_overwrite(spread_file, spread_dropout_file):
    minari_export.export_minari(spread_dropout_file, "spread-v0")
    with pytest.raises(minari_export.MinariExportError, match=r"already exists.*--overwrite"):
        minari_export.export_minari(spread_file, "spread-v0")
    assert minari.load_dataset("spread-v0").total_episodes == 4
    minari_export.export_minari(spread_file, "spread-v0", overwrite=True)
    dataset = minari.load_dataset("spread-v0")
    np.testing.assert_allclose(_returns(dataset), data_tools.load(spread_file).episode_returns)


def test_a_failed_export_leaves_no_dataset_and_keeps_the_one_it_would_replace(
    spread_file, spread_dropout_file, datasets_root, monkeypatch
):
    minari_export.export_minari(spread_dropout_file, "spread-v0")

    def fail(*arguments, **options):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(minari_export, "EPISODES_PER_WRITE", 2)  # fails after the first batch
    monkeypatch.setattr(minari.MinariDataset, "update_dataset_from_buffer", fail)
    for dataset_id, overwrite in (("other-v0", False), ("spread-v0", True)):
        with pytest.raises(OSError, match="No space"):
            minari_export.export_minari(spread_file, dataset_id, overwrite=overwrite)
    assert sorted(os.listdir(datasets_root)) == ["spread-v0"]  # no staging folder is left
    assert minari.load_dataset("spread-v0").total_episodes == 4
    assert os.environ["MINARI_DATASETS_PATH"] == os.fspath(datasets_root)


def test_a_missing_minari_names_the_install_line(spread_file, monkeypatch):
    monkeypatch.setitem(sys.modules, "minari", None)
    with pytest.raises(
        minari_export.MinariExportError,
        match=r"pip install -e '\.\[minari\]' in the mcgd-suite checkout",
    ):
        minari_export.export_minari(spread_file, "spread-v0")


def test_a_malformed_dataset_id_is_a_clear_error(spread_file):
    for dataset_id in ("spread", "../spread-v0"):
        with pytest.raises(minari_export.MinariExportError, match="not a Minari dataset id"):
            minari_export.export_minari(spread_file, dataset_id)


def test_missing_and_corrupt_files_are_the_loaders_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="check the path"):
        minari_export.export_minari(tmp_path / "none.h5", "spread-v0")
    corrupt = tmp_path / "corrupt.h5"
    corrupt.write_bytes(b"not hdf5" * 100)
    with pytest.raises(data_tools.CorruptDatasetError, match="not a readable HDF5 file"):
        minari_export.export_minari(corrupt, "spread-v0")
    with h5py.File(tmp_path / "empty.h5", "w"):
        pass
    with pytest.raises(data_tools.MissingKeyError):
        minari_export.export_minari(tmp_path / "empty.h5", "spread-v0")


def test_the_command_exports_and_reports_errors_as_one_line(spread_file, capsys):
    arguments = ["data", "export", os.fspath(spread_file), "--format", "minari"]
    assert main([*arguments, "--dataset-id", "mcgd/spread-expert-v0"]) == 0
    assert capsys.readouterr().out.startswith("OK mcgd/spread-expert-v0: Minari dataset in ")
    assert "mcgd" in minari.namespace.list_local_namespaces()
    assert main([*arguments, "--dataset-id", "mcgd/spread-expert-v0"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "already exists" in error
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Minari's warnings of unset metadata are not shown
        assert main([*arguments, "--dataset-id", "mcgd/spread-expert-v0", "--overwrite"]) == 0


def test_an_export_names_its_author_its_code_and_how_to_regenerate_it(spread_file):
    from mcgd_envs.package_version import package_version

    minari_export.export_minari(spread_file, "spread-expert-v0")
    dataset = minari.load_dataset("spread-expert-v0")
    metadata = dataset.storage.metadata
    assert metadata["author"] == {f"mcgd-suite {package_version()}"}
    description = metadata["description"]
    assert "Regenerate it with the mcgd-suite: `" in description
    assert data_tools.load(spread_file).metadata.created_by in description
    assert "minari download" not in description
    minari_export.export_minari(
        spread_file,
        "spread-expert-v1",
        author="A. Researcher",
        code_permalink="https://example.org/mcgd-suite/tree/v0.1.0",
    )
    named = minari.load_dataset("spread-expert-v1").storage.metadata
    assert named["author"] == {"A. Researcher"}
    assert named["code_permalink"] == "https://example.org/mcgd-suite/tree/v0.1.0"
