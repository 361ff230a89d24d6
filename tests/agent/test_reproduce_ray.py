"""``mcgd reproduce`` on Ray: the same numbers with 1 worker, 2 workers or a two-node cluster,
artefacts under ``--out``, a run stopped in the middle resumed from its checkpoint, a failing
task reported while the others finish, a killed worker retried, and one line where Ray is
missing."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mcgd_agent.commands.cli import main
from mcgd_agent.experiments.reproduce import run_suite

from ..processes import running
from .agent_testing import TINY_SUITE as TINY

ray = pytest.importorskip(
    "ray", reason="the Ray pipeline needs Ray: pip install -e '.[ray]' in the checkout"
)


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    return run_suite(TINY, tmp_path_factory.mktemp("here"), progress=False)["tasks"]


def test_two_local_workers_give_the_numbers_of_one(in_process, tmp_path):
    results = run_suite(TINY, tmp_path, progress=False, workers=2)
    assert results["tasks"] == in_process and results["errors"] == []
    run = tmp_path / "spread" / "mcgd-seed1"
    assert {path.name for path in run.iterdir()} >= {
        "checkpoint.pt",
        "train.log",
        "shift-eval.json",
    }


def assert_close_scores(found, expected):
    """Every method's per-seed scores under every shift equal, up to float rounding."""
    for env_id, task in expected.items():
        for method, by_shift in task["methods"].items():
            for shift, summary in by_shift.items():
                mine = found[env_id]["methods"][method][shift]["per_seed"]
                assert mine == pytest.approx(summary["per_seed"], rel=1e-3), (method, shift)


def test_stacked_seeds_on_two_local_workers_give_the_scores_of_one(in_process, tmp_path):
    results = run_suite(TINY, tmp_path, progress=False, workers=2, stack_seeds=True)
    assert results["errors"] == []
    assert_close_scores(results["tasks"], in_process)
    for seed in (0, 1):
        log = (tmp_path / "spread" / f"mcgd-seed{seed}" / "train.log").read_text()
        assert log == (tmp_path / "spread" / "mcgd-seed0" / "train.log").read_text()


@pytest.mark.slow
def test_a_two_node_cluster_gives_the_numbers_of_one(in_process, tmp_path):
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    try:
        results = run_suite(TINY, tmp_path, progress=False, address=cluster.address)
    finally:
        cluster.shutdown()
    assert results["tasks"] == in_process and results["workers"] == "cluster"


def test_a_failing_task_is_reported_and_the_others_finish(tmp_path, capsys):
    suite_file = tmp_path / "suite.json"
    tasks = [dict(vars(plan)) for plan in TINY.tasks]
    tasks.append({**tasks[0], "env_id": "mcgd/Tag-v0"})
    suite = {"name": "half-broken", "methods": ["bc"], "seeds": [0], "tasks": tasks}
    suite_file.write_text(json.dumps(suite))
    out, report = tmp_path / "out", tmp_path / "report.md"
    # A dangling link where Tag's dataset goes: its dataset cannot be written.
    (out / "tag").mkdir(parents=True)
    (out / "tag" / f"{tasks[0]['quality']}.h5").symlink_to(tmp_path / "nowhere")
    arguments = ["reproduce", "--suite", str(suite_file), "--out", str(out), "--workers", "2"]
    assert main([*arguments, "--report", str(report), "--no-progress"]) == 1
    results = json.loads((out / "results.json").read_text())
    assert list(results["tasks"]["mcgd/Spread-v0"]["methods"]) == ["bc"]
    assert results["tasks"]["mcgd/Tag-v0"]["methods"] == {}
    assert {error["job"] for error in results["errors"]} == {"dataset", "train", "evaluate"}
    assert "failed: dataset on mcgd/Tag-v0" in capsys.readouterr().err
    assert "- dataset on mcgd/Tag-v0: " in report.read_text().split("## Tasks that failed")[1]
    assert (out / "tag" / "dataset.error.log").read_text()


@pytest.mark.slow
def test_a_killed_worker_is_retried_and_the_numbers_hold(in_process, tmp_path):
    out, command = tmp_path / "out", two_worker_command(tmp_path)
    with running(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) as process:
        killed = _kill_a_busy_worker(process.pid, deadline=time.monotonic() + 120)
        _, stderr = process.communicate(timeout=300)
    assert killed and process.returncode == 0, stderr.decode()[-2000:]
    assert json.loads((out / "results.json").read_text())["tasks"] == in_process


@pytest.mark.slow
def test_ctrl_c_stops_the_workers_and_a_rerun_finishes_with_the_same_numbers(in_process, tmp_path):
    out, command = tmp_path / "out", two_worker_command(tmp_path)
    with running(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) as process:
        deadline = time.monotonic() + 120
        while not (out / "spread" / "expert.h5").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130
    assert stderr.decode().strip().splitlines() == [
        f"mcgd reproduce: interrupted; what finished is kept in '{out}'. Run the same "
        "command again to continue."
    ]
    rerun = subprocess.run(command, capture_output=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr.decode()[-2000:]
    assert json.loads((out / "results.json").read_text())["tasks"] == in_process


def test_workers_without_ray_is_one_line_naming_the_extra(monkeypatch, tmp_path, capsys):
    import importlib.util

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "ray" else find_spec(name, *a)
    )
    arguments = ["reproduce", "--out", str(tmp_path), "--workers", "2", "--no-progress"]
    assert main([*arguments, "--report", str(tmp_path / "r.md")]) == 2
    assert "pip install -e '.[ray]' in the mcgd-suite checkout" in capsys.readouterr().err


_SWEEP = {
    "name": "x",
    "methods": ["m", "bc"],
    "seeds": [0],
    "variants": {"m": {"algo": "mcgd", "config": {"q_weight": 0.5}}},
    "tasks": [
        {
            "env_id": "mcgd/Spread-v0",
            "quality": "expert",
            "dataset_episodes": 2,
            "train_steps": 2,
            "eval_episodes": 1,
        }
    ],
}
"""A valid suite file: variant ``m`` of MCGD and BC."""


@pytest.mark.parametrize(
    ("suite", "message"),
    [
        ({"name": "x", "methods": ["mcgd"], "seeds": [0]}, r"missing field\(s\) \['tasks'\]"),
        ({"name": "x", "methods": ["sac"], "seeds": [0], "tasks": []}, r"\['sac'\] are neither"),
        (
            {**_SWEEP, "variants": {"m": {"algo": "sac", "config": {}}}},
            r"variants\.m\.algo 'sac' is not an algorithm",
        ),
        (
            {**_SWEEP, "variants": {"m": {"algo": "mcgd", "config": {"width": 3}}}},
            r"variants\.m\.config has fields \['width'\] that mcgd does not have",
        ),
        (
            {**_SWEEP, "variants": {"m": {"algo": "mcgd", "config": {"q_weight": "big"}}}},
            r"q_weight must be a float, got 'big'.*variants\.m",
        ),
        (
            {**_SWEEP, "variants": {"m": {"algo": "mcgd", "config": {"q_weight": -1.0}}}},
            r"q_weight.*variants\.m",
        ),
        ({**_SWEEP, "shifts": ["none", "rain"]}, r"shifts \['none', 'rain'\] must be distinct"),
        ({**_SWEEP, "methods": ["bc", "bc"]}, r"name a method twice"),
        ({**_SWEEP, "variants": {}}, r"methods \['m'\] are neither algorithms nor variants"),
        ({**_SWEEP, "tasks": _SWEEP["tasks"] * 2}, r"name an environment twice"),
        (
            {**_SWEEP, "tasks": [{**_SWEEP["tasks"][0], "checkpoint_every": 0}]},
            r"tasks\[0\]\.checkpoint_every must be at least 1",
        ),
    ],
)
def test_a_bad_suite_file_is_one_line_naming_the_field(tmp_path, capsys, suite, message):
    import re

    path = tmp_path / "suite.json"
    path.write_text(json.dumps(suite))
    assert main(["reproduce", "--suite", str(path), "--out", str(tmp_path / "o")]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and re.search(message, error)


def two_worker_command(folder: Path) -> list[str]:
    """``mcgd reproduce`` of TINY (as a suite file in ``folder``) on 2 Ray workers, into
    ``folder/out``, as a command line of its own process."""
    suite = {"name": TINY.name, "methods": list(TINY.methods), "seeds": list(TINY.seeds)}
    suite["tasks"] = [dict(vars(plan)) for plan in TINY.tasks]
    (folder / "suite.json").write_text(json.dumps(suite))
    arguments = ["--suite", str(folder / "suite.json"), "--out", str(folder / "out")]
    arguments += ["--report", str(folder / "r.md"), "--workers", "2", "--no-progress"]
    return [sys.executable, "-m", "mcgd_agent.commands.cli", "reproduce", *arguments]


def _kill_a_busy_worker(driver: int, deadline: float) -> bool:
    """SIGKILLs the first worker process of the Ray that ``driver`` started found running a
    suite job (its title is ``ray::_on_one_thread``); ``False`` if none appeared before
    ``deadline``. Another Ray's workers on this machine are left alone."""
    while time.monotonic() < deadline:
        for proc in Path("/proc").iterdir():
            try:
                title = (proc / "cmdline").read_bytes().split(b"\0")[0]
            except OSError:
                continue
            if title.startswith(b"ray::_on_one_thread") and driver in _ancestors(proc.name):
                try:
                    os.kill(int(proc.name), signal.SIGKILL)
                except ProcessLookupError:  # it finished meanwhile
                    continue
                return True
        time.sleep(0.05)
    return False


@pytest.mark.slow
def test_a_run_stopped_in_the_middle_resumes_from_its_last_checkpoint(tmp_path):
    from mcgd_agent.base.checkpoint import load_checkpoint

    plan = {**_SWEEP["tasks"][0], "train_steps": 3000, "checkpoint_every": 100}
    suite = {**_SWEEP, "name": "long", "methods": ["bc"], "shifts": ["none"], "tasks": [plan]}
    (tmp_path / "suite.json").write_text(json.dumps(suite))
    out, run = tmp_path / "out", tmp_path / "out" / "spread" / "bc-seed0"
    command = [sys.executable, "-m", "mcgd_agent.commands.cli", "reproduce", "--no-progress"]
    command += ["--suite", str(tmp_path / "suite.json"), "--out", str(out), "--workers", "2"]
    command += ["--report", str(tmp_path / "r.md")]
    with running(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) as process:
        deadline = time.monotonic() + 180
        while not (run / "checkpoint.pt").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr.decode()[-2000:]
    stopped_at = load_checkpoint(run)["step"]
    assert 100 <= stopped_at < 3000 and stopped_at % 100 == 0
    assert not (run / "shift-eval.json").exists()
    rerun = subprocess.run(command, capture_output=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr.decode()[-2000:]
    assert f"resumed from the checkpoint of step {stopped_at}" in (run / "train.log").read_text()
    assert load_checkpoint(run)["step"] == 3000 and (run / "shift-eval.json").exists()


def _ancestors(pid: str) -> set[int]:
    """The process ids above ``pid`` (its parent, the parent's parent, ...)."""
    found = set()
    while pid not in ("0", "1"):
        try:
            stat = (Path("/proc") / pid / "stat").read_text()
        except OSError:
            break
        pid = stat.rsplit(")", 1)[1].split()[1]
        found.add(int(pid))
    return found


class _FakeRay:
    """Records what a :class:`_Submitter` submits, on a pretend cluster of ``cpus`` CPUs."""

    def __init__(self, cpus: int) -> None:
        self.cpus, self.submitted = cpus, []

    def cluster_resources(self) -> dict:
        return {"CPU": float(self.cpus)}

    def remote(self, **_resources):
        fake = self

        class Job:
            def options(self, **_more):
                return self

            def remote(self, function, *arguments):
                fake.submitted.append((function.__name__, arguments[0], *arguments[1:3]))
                return len(fake.submitted)

        return lambda _function: Job()


def test_a_run_is_submitted_only_when_a_cpu_is_free_for_its_training(tmp_path):
    from mcgd_agent.experiments.ray_suite import _Submitter
    from mcgd_agent.experiments.suite_jobs import dataset_path

    suite = dataclasses.replace(TINY, seeds=(0, 1, 2))
    dataset_path(suite.tasks[0], tmp_path).parent.mkdir(parents=True)
    dataset_path(suite.tasks[0], tmp_path).write_bytes(b"")
    fake = _FakeRay(cpus=2)
    submitter = _Submitter(fake, suite, tmp_path, here=True, device="cpu", gpus_per_run=0.0)
    assert submitter.tasks == 2 * len(suite.methods) * 3 and submitter.submit_datasets() == {}
    first = submitter.submit_runs(training=0)
    assert [job for job, *_ in first.values()] == ["train", "evaluate"] * 2
    assert submitter.submit_runs(training=2) == {}
    assert len(submitter.submit_runs(training=1)) == 2  # one training ended: one run more
    names = [name for name, *_ in fake.submitted]
    assert names == ["local_train", "local_evaluate"] * 3


def test_stacked_seeds_are_one_training_task_with_an_evaluation_per_seed(tmp_path):
    from mcgd_agent.experiments.ray_suite import _Submitter
    from mcgd_agent.experiments.suite_jobs import dataset_path

    suite = dataclasses.replace(TINY, seeds=(0, 1, 2))
    dataset_path(suite.tasks[0], tmp_path).parent.mkdir(parents=True)
    dataset_path(suite.tasks[0], tmp_path).write_bytes(b"")
    fake = _FakeRay(cpus=1)
    submitter = _Submitter(fake, suite, tmp_path, True, "cpu", 0.0, stack_seeds=True)
    assert submitter.tasks == len(suite.methods) * (1 + 3) and submitter.submit_datasets() == {}
    first = submitter.submit_runs(training=0)
    assert [(job, seeds) for job, _, _, seeds in first.values()] == [
        ("train", (0, 1, 2)),
        ("evaluate", (0,)),
        ("evaluate", (1,)),
        ("evaluate", (2,)),
    ]
    assert [name for name, *_ in fake.submitted] == ["local_train"] + ["local_evaluate"] * 3
    assert fake.submitted[0][2:] == ("mcgd", (0, 1, 2))
