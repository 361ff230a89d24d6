"""``mcgd data``: the card, validation, OMAR import, and one-line errors for bad files."""

from __future__ import annotations

import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from data_tools import load
from mcgd_agent.commands.cli import main


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main(["data", *map(str, argv)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_info_prints_the_dataset_card(capsys, dataset_path):
    code, out, err = run(capsys, "info", dataset_path)
    assert code == 0 and err == ""
    assert "Environment: mcgd/Spread-v0" in out
    assert "Quality:     medium" in out
    assert "20 transitions in 4 episodes (length 1 to 10, mean 5.0)" in out
    returns = load(dataset_path).episode_returns
    assert f"Team return: {returns.mean():.1f} ± {returns.std():.1f}" in out
    scores = 100 * (returns + 10) / 40
    assert f"Normalised:  {scores.mean():.1f} ± {scores.std():.1f}" in out
    assert "episode reset seeds 100 to 103 (4 distinct, 0 unknown)" in out
    assert "friction (world): mean 0.4, range [0.4, 0.4]" in out
    assert "dropout_agent int64 (4,)" in out


def test_validate_prints_ok_and_a_summary(capsys, dataset_path):
    code, out, err = run(capsys, "validate", dataset_path)
    assert code == 0 and err == ""
    assert out.startswith(f"OK {dataset_path}: mcgd/Spread-v0, medium: 20 transitions")


def test_import_omar_writes_a_valid_file(capsys, tmp_path):
    folder = tmp_path / "omar"
    folder.mkdir()
    rng = np.random.default_rng(1)
    steps = rng.normal(size=(4, 26, 3, 16))  # 4 episodes of 25 steps, Tag's 3 agents
    for i in range(3):
        np.save(folder / f"obs_{i}.npy", steps[:, :-1, i].reshape(100, 16))
        np.save(folder / f"next_obs_{i}.npy", steps[:, 1:, i].reshape(100, 16))
        np.save(folder / f"acs_{i}.npy", rng.uniform(-1, 1, size=(100, 2)))
        np.save(folder / f"rews_{i}.npy", rng.normal(size=100))
        np.save(folder / f"dones_{i}.npy", np.zeros(100))
    output = tmp_path / "tag.h5"
    code, out, err = run(
        capsys,
        "import-omar",
        folder,
        "-o",
        output,
        "--env",
        "mcgd/Tag-v0",
        "--quality",
        "random",
        "--agents",
        "a,b,c",
        "--ref-random",
        "-4.1",
        "--ref-expert",
        "207.9",
    )
    assert code == 0, err
    assert out.startswith(f"OK {output}: mcgd/Tag-v0, random: 100 transitions in 4 episodes")
    dataset = load(output)
    assert dataset.agents == ("a", "b", "c")
    assert (dataset.ref_random_return, dataset.ref_expert_return) == (-4.1, 207.9)


@pytest.mark.parametrize("command", ["info", "validate"])
def test_truncated_file_gives_one_error_line(capsys, tmp_path, dataset_path, command):
    cut = tmp_path / "cut.h5"
    cut.write_bytes(dataset_path.read_bytes()[:1000])
    code, out, err = run(capsys, command, cut)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"mcgd data: error: '{cut}' is not a readable HDF5 file")


def edited_copy(tmp_path, dataset_path, edit):
    copy = tmp_path / "edited.h5"
    shutil.copy(dataset_path, copy)
    with h5py.File(copy, "r+") as file:
        edit(file)
    return copy


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda f: f.__delitem__("rewards"), "has no array 'rewards'"),
        (lambda f: f.attrs.__setitem__("format_version", 3), "has format_version 3; this reader"),
        (lambda f: f["truncations"].__setitem__(0, True), "which ends no episode"),
    ],
)
def test_bad_file_gives_one_error_line(capsys, tmp_path, dataset_path, edit, message):
    path = edited_copy(tmp_path, dataset_path, edit)
    code, _, err = run(capsys, "validate", path)
    assert code == 2
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


@pytest.mark.parametrize("command", ["info", "validate"])
def test_env_mismatch_gives_one_error_line(capsys, dataset_path, command):
    code, out, err = run(capsys, command, dataset_path, "--env", "mcgd/World-v0")
    assert code == 2 and out == ""
    assert err == (
        f"mcgd data: error: '{dataset_path}' holds data of 'mcgd/Spread-v0', not "
        "'mcgd/World-v0'. Use a dataset recorded in 'mcgd/World-v0', or expect 'mcgd/Spread-v0'.\n"
    )


def test_missing_file_gives_one_error_line(capsys, tmp_path):
    code, _, err = run(capsys, "info", tmp_path / "absent.h5")
    assert code == 2
    assert (
        err == f"mcgd data: error: No dataset file at '{tmp_path / 'absent.h5'}'; check the path.\n"
    )


def test_unknown_env_in_import_gives_one_error_line(capsys, tmp_path):
    code, _, err = run(
        capsys,
        "import-omar",
        tmp_path,
        "-o",
        tmp_path / "x.h5",
        "--env",
        "mcgd/Nope-v0",
        "--quality",
        "expert",
    )
    assert code == 2 and err.count("\n") == 1 and "Unknown environment id 'mcgd/Nope-v0'" in err


def test_installed_command_exits_nonzero_without_traceback(tmp_path):
    noise = tmp_path / "noise.h5"
    noise.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(200))
    result = subprocess.run(
        [sys.executable, "-m", "mcgd_agent.commands.cli", "data", "validate", str(noise)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stdout == ""
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert "is not a readable HDF5 file" in result.stderr
