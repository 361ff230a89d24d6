"""Behaviour-policy files carry their SHA-256: the shipped ones in their ``levels.json``, a run's
snapshots and checkpoint in sidecars; a damaged file is refused, naming it."""

import hashlib
import json
import shutil

import pytest

from data_tools.behavior import catalogue
from data_tools.behavior.catalogue import POLICY_ROOT
from data_tools.behavior.levels import export_levels
from data_tools.behavior.trainer import BehaviorTrainer
from data_tools.common.digests import DigestMismatchError, digest_path
from data_tools.generation.generate import load_level

from .test_behavior_training import SHORT

SHIPPED_FOLDERS = sorted(path.parent for path in POLICY_ROOT.glob("*/levels.json"))


def flip_one_byte(path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("folder", SHIPPED_FOLDERS, ids=lambda folder: folder.name)
def test_every_shipped_policy_file_matches_its_recorded_digest(folder):
    recorded = json.loads((folder / "levels.json").read_text())["sha256"]
    on_disk = {str(path.relative_to(folder)): path for path in folder.rglob("*.pt")}
    assert sorted(recorded) == sorted(on_disk)
    for file, path in on_disk.items():
        assert hashlib.sha256(path.read_bytes()).hexdigest() == recorded[file], file


@pytest.fixture
def spread_copy(tmp_path, monkeypatch):
    """A copy of the shipped Spread policies, loaded in place of the shipped ones."""
    shutil.copytree(POLICY_ROOT / "spread", tmp_path / "spread")
    monkeypatch.setattr(catalogue, "POLICY_ROOT", tmp_path)
    return tmp_path / "spread"


def test_intact_shipped_policies_load_with_their_recorded_digest(spread_copy):
    recorded = json.loads((spread_copy / "levels.json").read_text())["sha256"]
    level = load_level("mcgd/Spread-v0", "expert")
    assert level.policies[0].fingerprint == recorded["expert.pt"]


@pytest.mark.parametrize(
    ("quality", "file"), [("expert", "expert.pt"), ("medium-replay", "replay/step_000030000.pt")]
)
def test_a_shipped_policy_with_one_flipped_byte_is_refused_naming_the_file(
    spread_copy, quality, file
):
    flip_one_byte(spread_copy / file)
    with pytest.raises(DigestMismatchError) as raised:
        load_level("mcgd/Spread-v0", quality)
    assert str(raised.value).startswith(
        f"'{spread_copy / file}' does not match the SHA-256 recorded in "
        f"'{spread_copy / 'levels.json'}'"
    )
    assert "\n" not in str(raised.value)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    BehaviorTrainer(SHORT, run).train(progress=False)
    return run


def test_export_records_the_digest_of_every_file_it_ships(short_run, tmp_path):
    folder = export_levels(short_run, tmp_path / "spread", episodes=2)
    recorded = json.loads((folder / "levels.json").read_text())["sha256"]
    shipped = {str(path.relative_to(folder)) for path in folder.rglob("*.pt")}
    assert sorted(recorded) == sorted(shipped)
    for file in shipped:
        assert hashlib.sha256((folder / file).read_bytes()).hexdigest() == recorded[file]


def test_export_refuses_a_damaged_snapshot(short_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(short_run, run)
    for snapshot in (run / "snapshots").glob("*.pt"):
        assert digest_path(snapshot).is_file()
        flip_one_byte(snapshot)
    with pytest.raises(
        DigestMismatchError, match=r"'.*snapshots/step_000000[24]00\.pt' does not match"
    ):
        export_levels(run, tmp_path / "spread", episodes=2)


def test_resume_refuses_a_damaged_behaviour_checkpoint(short_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(short_run, run)
    flip_one_byte(run / "checkpoint.pt")
    with pytest.raises(DigestMismatchError, match=f"'{run / 'checkpoint.pt'}' does not match"):
        BehaviorTrainer(SHORT, run).resume()


def test_export_without_a_folder_names_both_ways(short_run):
    with pytest.raises(ValueError, match=r"--to DIR\); replacing .* takes --replace-shipped"):
        export_levels(short_run, None, episodes=2)


def test_export_refuses_to_replace_levels_without_overwrite(short_run, tmp_path):
    folder = export_levels(short_run, tmp_path / "spread", episodes=2)
    before = (folder / "levels.json").read_bytes()
    with pytest.raises(ValueError, match="holds behaviour levels already.*--overwrite"):
        export_levels(short_run, folder, episodes=2)
    assert (folder / "levels.json").read_bytes() == before
    assert export_levels(short_run, folder, episodes=2, overwrite=True) == folder


def test_replacing_the_shipped_policies_of_an_installed_copy_is_refused(
    short_run, tmp_path, monkeypatch
):

    installed = tmp_path / "site-packages" / "data_tools" / "behavior" / "policies"
    monkeypatch.setattr(catalogue, "POLICY_ROOT", installed)
    with pytest.raises(ValueError, match="belong to an installed copy of the package"):
        export_levels(short_run, None, episodes=2, replace_shipped=True)
    assert not installed.exists()
