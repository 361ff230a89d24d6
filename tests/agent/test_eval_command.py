"""`mcgd eval`: any policy (run directory, random, module:factory) under shifts, its files, and
one error line for every bad input."""

import dataclasses
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import mcgd_envs
from mcgd_agent.commands.cli import main
from mcgd_agent.commands.train_eval import parse_seeds
from mcgd_agent.training.trainer import Trainer
from mcgd_envs.evaluation import SHIFTS
from mcgd_envs.rollout import run_episodes

from .agent_testing import TINY, TINY_TRAIN, write_scripted_spread

DOCS = Path(__file__).parents[2] / "docs" / "evaluate-your-policy.md"
SPREAD = ["--env", "mcgd/Spread-v0"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    dataset = write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 8, seed=0)
    out = tmp_path_factory.mktemp("runs") / "tiny"
    Trainer(dataset, out, "mcgd", dataclasses.replace(TINY_TRAIN, steps=2), TINY).train(
        progress=False
    )
    return out


USER_MODULES = ("my_policy", "zero_policy")


@pytest.fixture
def in_folder(tmp_path, monkeypatch):
    """Runs the test in ``tmp_path``; ``sys.path`` and the user modules are restored after."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))
    yield tmp_path
    for name in USER_MODULES:
        sys.modules.pop(name, None)


def error_line(capsys) -> str:
    """The only stderr line, which must be a ``mcgd eval`` error."""
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mcgd eval: error: ")
    return lines[0]


def evaluate(tmp_path, *arguments) -> dict:
    """Runs ``mcgd eval`` with ``arguments`` and returns its JSON results (replacing the file
    an earlier call wrote)."""
    out = tmp_path / "scores.json"
    assert main(["eval", *arguments, "--json", str(out), "--overwrite"]) == 0
    return json.loads(out.read_text())


def test_random_policy_writes_json_markdown_and_plot(tmp_path, capsys):
    files = {name: tmp_path / name for name in ("scores.json", "scores.md", "scores.png")}
    arguments = ["eval", "--policy", "random", *SPREAD, "--episodes", "3", "--seeds", "0-2"]
    files_arguments = ["--markdown", str(files["scores.md"]), "--plot", str(files["scores.png"])]
    assert main([*arguments, "--json", str(files["scores.json"]), *files_arguments]) == 0
    results = json.loads(files["scores.json"].read_text())
    assert list(results) == [*SHIFTS, "metadata"]
    for shift in SHIFTS:
        entry = results[shift]
        assert isinstance(entry["mean"], float) and isinstance(entry["std"], float)
        assert len(entry["per_seed"]) == 3 and len(entry["normalized"]["per_seed"]) == 3
        assert entry["mean"] == pytest.approx(np.mean(entry["per_seed"]))
        assert entry["std"] == pytest.approx(np.std(entry["per_seed"]))
        low, high = entry["ci95"]
        assert entry["iqm"] == pytest.approx(np.mean(entry["per_seed"]))  # 3 seeds: none cut
        assert min(entry["per_seed"]) <= low <= entry["iqm"] <= high <= max(entry["per_seed"])
        assert entry["normalized"]["iqm"] == pytest.approx(np.mean(entry["normalized"]["per_seed"]))
    metadata = results["metadata"]
    assert (metadata["policy"], metadata["seeds"], metadata["episodes"]) == ("random", [0, 1, 2], 3)
    assert metadata["reference_returns"]["random"] == pytest.approx(153.83, abs=0.01)
    report = files["scores.md"].read_text()
    assert all(f"| {shift} " in report or f" {shift} |" in report for shift in SHIFTS)
    assert files["scores.png"].read_bytes()[:4] == b"\x89PNG"
    none = results["none"]
    row = f"| random | {none['mean']:.1f} ± {none['std']:.1f}, IQM {none['iqm']:.1f} ["
    assert row in capsys.readouterr().out


def test_the_same_seeds_give_the_same_scores(tmp_path):
    arguments = ["--policy", "random", *SPREAD, "--episodes", "2", "--seeds", "0,4"]
    first, second = evaluate(tmp_path, *arguments), evaluate(tmp_path, *arguments)
    assert all(first[shift] == second[shift] for shift in SHIFTS)
    other = evaluate(tmp_path, "--policy", "random", *SPREAD, "--episodes", "2", "--seeds", "1,4")
    assert other["none"]["per_seed"][0] != first["none"]["per_seed"][0]
    assert other["none"]["per_seed"][1] == first["none"]["per_seed"][1]


def test_a_shipped_level_is_scored_and_loses_under_dropout(tmp_path):
    arguments = ["--episodes", "4", "--seeds", "3", "--shift", "none,dropout"]
    expert = evaluate(tmp_path, "--policy", "expert", *SPREAD, *arguments)
    assert expert["none"]["mean"] > 450  # the expert's return; random actions score ~160
    assert expert["dropout"]["mean"] < expert["none"]["mean"]
    assert expert["metadata"]["policy"] == "expert"


@pytest.mark.parametrize(
    ("text", "message"),
    [("{dropout", "is not JSON"), ('{"dropout": 3}', "must be a JSON object of shift")],
)
def test_shift_options_that_are_not_an_object_of_objects_are_one_error_line(capsys, text, message):
    arguments = ["eval", "--policy", "random", *SPREAD, "--shift-options", text]
    assert main(arguments) == 2
    assert message in capsys.readouterr().err


def test_a_level_the_task_does_not_ship_is_one_error_line(capsys):
    assert main(["eval", "--policy", "good", *SPREAD, "--episodes", "1", "--seeds", "0"]) == 2
    assert "mcgd/Spread-v0 has no behaviour level 'good'" in capsys.readouterr().err


def test_the_documented_example_policy_runs_and_beats_random(in_folder):
    example = re.findall(r"```python\n(.*?)```", DOCS.read_text(), re.S)[0]
    (in_folder / "my_policy.py").write_text(example)
    arguments = [*SPREAD, "--episodes", "10", "--seeds", "0-1", "--shift", "none,dropout"]
    seeker = evaluate(in_folder, "--policy", "my_policy:LandmarkSeeker", *arguments)
    random = evaluate(in_folder, "--policy", "random", *arguments)
    assert list(seeker["metadata"]["shifts"]) == ["none", "dropout"]
    assert seeker["none"]["mean"] > random["none"]["mean"] + 250
    assert seeker["none"]["normalized"]["mean"] > 85
    assert seeker["dropout"]["mean"] < seeker["none"]["mean"] - 50


def test_the_documented_python_example_compares_two_policies(in_folder, capsys):
    policy, script = re.findall(r"```python\n(.*?)```", DOCS.read_text(), re.S)
    (in_folder / "my_policy.py").write_text(policy)
    sys.path.insert(0, str(in_folder))
    exec(compile(script, "evaluate-your-policy.md", "exec"), {})
    table = capsys.readouterr().out.splitlines()
    assert [line.split(" | ")[0] for line in table[2:]] == [
        "| random",
        "| my_policy:LandmarkSeeker",
    ]
    assert (in_folder / "scores.png").read_bytes()[:4] == b"\x89PNG"


def test_a_user_policy_of_zeros_scores_what_zero_actions_score(in_folder):
    (in_folder / "zero_policy.py").write_text(
        "import numpy as np\n\n"
        "class Zeros:\n"
        "    def __init__(self, env):\n"
        "        self.shape = (len(env.agents), env.act_dim)\n"
        "    def reset(self, seed=None):\n"
        "        pass\n"
        "    def act_batch(self, observations, states=None):\n"
        "        return np.zeros((len(observations), *self.shape))\n"
    )
    arguments = [*SPREAD, "--episodes", "4", "--seeds", "2", "--shift", "none"]
    zeros = evaluate(in_folder, "--policy", "zero_policy:Zeros", *arguments)
    env = mcgd_envs.vector_env("mcgd/Spread-v0", 4, seed=8)
    direct = run_episodes(env, lambda obs, states: np.zeros((4, 3, 2)), seed=8).returns.mean()
    assert zeros["none"]["per_seed"] == [pytest.approx(direct)]


def test_a_run_directory_is_scored_in_its_training_env(run_dir, tmp_path):
    arguments = ["--policy", str(run_dir), "--episodes", "2", "--seeds", "0-1"]
    first, second = evaluate(tmp_path, *arguments), evaluate(tmp_path, *arguments)
    assert first["metadata"]["env_id"] == "mcgd/Spread-v0"
    assert all(len(first[shift]["per_seed"]) == 2 for shift in SHIFTS)
    assert all(first[shift] == second[shift] for shift in SHIFTS)


@pytest.mark.parametrize(
    ("policy", "message"),
    [
        ("nosuchmodule:make", "cannot import module 'nosuchmodule'"),
        ("os:nothing", "os.nothing does not exist"),
        ("builtins:str", "its str object lacks reset and act"),
        ("runs/no-such-run", "'runs/no-such-run' does not exist as a run directory"),
    ],
)
def test_a_bad_policy_is_one_error_line(in_folder, capsys, policy, message):
    assert main(["eval", "--policy", policy, *SPREAD, "--episodes", "1", "--seeds", "0"]) == 2
    assert message in error_line(capsys)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--policy", "random", "--env", "mcgd/Sprad-v0"], "Unknown environment id"),
        (["--policy", "random"], "needs --env"),
        (["--policy", "random", *SPREAD, "--shift", "gravity"], "unknown shift(s) ['gravity']"),
        (["--policy", "random", *SPREAD, "--seeds", "0,x"], "'x' is not a seed or a range"),
        (["--policy", "random", *SPREAD, "--episodes", "0"], "episodes must be at least 1"),
    ],
)
def test_bad_options_are_one_error_line(capsys, arguments, message):
    assert main(["eval", *arguments]) == 2
    assert message in error_line(capsys)


def test_a_run_in_an_env_of_other_sizes_is_one_error_line(run_dir, capsys):
    assert main(["eval", "--policy", str(run_dir), "--env", "mcgd/Tag-v0"]) == 2
    assert "evaluate it in a matching environment" in error_line(capsys)


@pytest.mark.parametrize(
    ("text", "seeds"), [("0-4", [0, 1, 2, 3, 4]), ("0,2", [0, 2]), (" 0-1, 7", [0, 1, 7])]
)
def test_seeds_are_ranges_and_lists(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a", "'a' is not a seed"),
        ("4-2", "'4-2' is not a seed"),
        ("-1", "'-1' is not a seed"),
        ("0,,1", "'' is not a seed"),
        ("0-2,1", "names a seed twice"),
    ],
)
def test_bad_seeds_are_clear_errors(text, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        parse_seeds(text)


def test_acting_changes_an_mcgd_runs_sampler_and_refuses_other_fields(run_dir, capsys):
    from mcgd_agent.training.algorithms import load_policy

    policy = load_policy(run_dir, acting={"node_update": "ddpm", "candidate_selection": "final"})
    assert (policy.settings.node_update, policy.settings.selection) == ("ddpm", "final")
    assert load_policy(run_dir).settings.selection == "start"
    arguments = ["eval", "--policy", str(run_dir), "--episodes", "1", "--seeds", "0"]
    out = run_dir.parent / "acting.json"
    acting = '{"node_update": "ddim", "num_candidates": 3}'
    assert main([*arguments, "--shift", "none", "--acting", acting, "--json", str(out)]) == 0
    capsys.readouterr()
    metadata = json.loads(out.read_text())["metadata"]
    assert metadata["acting"] == {"node_update": "ddim", "num_candidates": 3}
    for acting, message in [
        ('{"q_weight": 0}', "['q_weight'] do not change how a 'mcgd' run acts"),
        ('{"num_candidates": "many"}', "--acting: num_candidates must be an int"),
        ('{"candidate_selection": "best"}', "candidate_selection must be one of"),
        ("[1]", "--acting must be a JSON object"),
    ]:
        assert main([*arguments, "--acting", acting]) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], lines


def test_acting_is_refused_for_a_policy_that_is_not_a_run(capsys):
    arguments = ["eval", "--policy", "random", "--env", "mcgd/Spread-v0", "--episodes", "1"]
    assert main([*arguments, "--acting", '{"num_candidates": 5}']) == 2
    assert "is not a run directory of 'mcgd train'" in capsys.readouterr().err


def test_eval_along_severities_prints_the_curves_and_writes_every_point(tmp_path, capsys):
    out = {name: tmp_path / f"r.{suffix}" for name, suffix in [("json", "json"), ("md", "md")]}
    picture = tmp_path / "curves.png"
    arguments = ["eval", "--policy", "random", "--env", "mcgd/Spread-v0", "--severity", "0.5,2"]
    arguments += ["--episodes", "2", "--seeds", "0,1", "--no-progress", "--json", str(out["json"])]
    arguments += ["--markdown", str(out["md"]), "--plot", str(picture)]
    assert main(arguments) == 0
    printed = capsys.readouterr().out
    assert "## attribute" in printed and "## dropout" in printed and "robustness (%)" in printed
    results = json.loads(out["json"].read_text())
    assert results["severities"] == [0.0, 0.5, 2.0]
    for shift in ("attribute", "dropout"):
        assert [len(entry["per_seed"]) for entry in results["curves"][shift]] == [2, 2, 2]
        assert "normalized" in results["curves"][shift][0]  # the task's reference returns
        assert len(results["robustness"][shift]["per_seed"]) == 2
    assert out["md"].read_text().startswith("# mcgd/Spread-v0: robustness curves")
    assert picture.read_bytes()[:4] == b"\x89PNG"


def test_eval_refuses_severities_out_of_order(capsys):
    arguments = ["eval", "--policy", "random", "--env", "mcgd/Spread-v0", "--severity", "1,0.5"]
    assert main(arguments) == 2
    assert "--severity must be increasing severities >= 0" in capsys.readouterr().err
