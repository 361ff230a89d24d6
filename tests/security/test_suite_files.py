"""A suite file is checked whole before anything runs: the names that become parts of paths
(the suite's, a variant's, a task's quality) against a safe pattern, so none leaves ``--out``,
and every task for an environment and quality the suite can generate."""

from __future__ import annotations

import json

import pytest

from mcgd_agent.commands.cli import main
from mcgd_agent.experiments.suites import load_suite

TASK = {
    "env_id": "mcgd/Spread-v0",
    "quality": "expert",
    "dataset_episodes": 2,
    "train_steps": 1,
    "eval_episodes": 1,
}
SUITE = {"name": "safe", "methods": ["bc"], "seeds": [0], "shifts": ["none"], "tasks": [TASK]}
UNSAFE = ["../../../x", "/tmp/x", "a/b", "..", ".hidden", "", "x" * 65, "tab\tname"]


def suite_with(place: str, name: str) -> dict:
    if place == "name":
        return {**SUITE, "name": name}
    if place == "variant":
        variant = {"algo": "bc", "config": {}}
        return {**SUITE, "methods": [name], "variants": {name: variant}}
    return {**SUITE, "tasks": [{**TASK, "quality": name}]}


@pytest.mark.parametrize("place", ["name", "variant", "quality"])
@pytest.mark.parametrize("name", UNSAFE)
def test_an_unsafe_name_is_refused(place, name, tmp_path):
    path = tmp_path / "suite.json"
    path.write_text(json.dumps(suite_with(place, name)))
    with pytest.raises(ValueError, match="is not a safe name"):
        load_suite(path)


@pytest.mark.parametrize("name", ["expert", "medium-replay", "mcgd.k10_v2"])
def test_safe_names_pass(name, tmp_path):
    path = tmp_path / "suite.json"
    path.write_text(json.dumps(suite_with("variant", name)))
    assert load_suite(path).methods == (name,)


def test_reproduce_refuses_it_before_writing_anything(tmp_path, capsys):
    path = tmp_path / "suite.json"
    path.write_text(json.dumps(suite_with("variant", "../../escaped")))
    out = tmp_path / "out"
    arguments = ["reproduce", "--suite", str(path), "--out", str(out), "--no-progress"]
    assert main([*arguments, "--report", str(tmp_path / "report.md")]) == 2
    assert "is not a safe name" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["suite.json"]


@pytest.mark.parametrize(
    ("task", "message"),
    [
        ({**TASK, "env_id": "mcgd/Spread-Dropout-v0"}, "is a shifted world; name the standard one"),
        ({**TASK, "quality": "good"}, "'good' is not a level of mcgd/Spread-v0"),
    ],
)
def test_a_task_that_cannot_be_generated_is_refused_before_anything_runs(task, message, tmp_path):
    path = tmp_path / "suite.json"
    path.write_text(json.dumps({**SUITE, "tasks": [task]}))
    with pytest.raises(ValueError, match=message):
        load_suite(path)
