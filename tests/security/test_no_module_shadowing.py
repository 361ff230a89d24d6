"""Only a ``module:factory`` the user names loads the user's code, and a file in the working
directory never replaces an installed module: a ``pettingzoo.py`` or ``json.py`` beside the
user's policy stays unread by ``mcgd eval``."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mcgd_envs.policies import import_user_module

EVAL = ["eval", "--env", "mcgd/Spread-v0", "--episodes", "1", "--seeds", "0", "--shift", "none"]


def folder_with_impostors(folder: Path) -> Path:
    """``folder`` holding a policy module and, beside it, modules named like installed ones
    that each leave a marker file when imported."""
    for name in ("pettingzoo", "json", "fractions", "xml"):
        (folder / f"{name}.py").write_text(f"open({str(folder / ('ran-' + name))!r}, 'w')\n")
    (folder / "my_policy.py").write_text(
        "from mcgd_envs.policies import RandomPolicy\n\n\ndef make(env):\n"
        "    return RandomPolicy(env)\n"
    )
    return folder


def markers(folder: Path) -> list[str]:
    return sorted(path.name for path in folder.glob("ran-*"))


@pytest.mark.parametrize("policy", ["random", "my_policy:make"])
def test_mcgd_eval_reads_no_module_of_the_working_directory_but_the_named_one(policy, tmp_path):
    folder = folder_with_impostors(tmp_path)
    command = shutil.which("mcgd")
    assert command, "the mcgd entry point is not installed (pip install -e .)"
    done = subprocess.run(
        [command, *EVAL, "--policy", policy, "--no-progress"],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert markers(folder) == []


def test_a_user_module_is_found_in_the_folder_only_while_it_is_imported(tmp_path):
    folder = folder_with_impostors(tmp_path)
    (folder / "user_policy_only_here.py").write_text("VALUE = 7\n")
    before = list(sys.path)
    module = import_user_module("user_policy_only_here", folder)
    assert module.VALUE == 7
    assert sys.path == before
    json_module = import_user_module("json", folder)
    assert json_module.__file__ != str(folder / "json.py")
    assert markers(folder) == []
    with pytest.raises(ImportError):
        import_user_module("no_such_user_module", folder)
