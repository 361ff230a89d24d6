"""A suite on Ray: every dataset, training run and evaluation is one Ray task (1 CPU, torch on
one thread), chained by object references: a training run waits for its dataset, an
evaluation for its run. Ray schedules them on the local cores (``workers``) or on a cluster
(``address``, from ``ray start --head`` and ``ray start --address ...`` on the other machines).

The workers of a Ray started here share the driver's file system, so they run the local jobs
of :mod:`mcgd_agent.experiments.suite_jobs` in ``--out`` itself: a training run checkpoints
there as it goes (``TaskPlan.checkpoint_every``), and a suite stopped in the middle of a run
resumes it from its last checkpoint. On a cluster they run the portable jobs: each takes the
files it needs as bytes and returns the files it made, which the driver writes under ``--out``
as each task finishes, so nothing depends on the workers sharing the driver's file system and
an interrupted suite keeps every finished task. A worker process that dies in the middle of a
task (killed, out of memory) is retried (``MAX_RETRIES``); a task that raises is reported, its
dependants fail with it, and the others finish.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from tqdm import tqdm

from mcgd_agent.experiments.suite_jobs import (
    EVAL_NAME,
    dataset_path,
    local_dataset,
    local_evaluate,
    local_train,
    portable_dataset,
    portable_evaluate,
    portable_train,
    read_files,
    run_path,
    write_files,
)
from mcgd_agent.experiments.suites import Suite, TaskPlan

MAX_RETRIES = 3
"""Times Ray reruns a task whose worker process died."""

Evaluations = dict[tuple[str, str], dict[int, dict[str, Any]]]
"""``(env_id, method) -> {seed: evaluate_under_shifts results}``."""


def run_on_ray(
    suite: Suite,
    out: Path,
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    device: str = "cpu",
    gpus_per_run: float = 0.0,
) -> tuple[Evaluations, list[dict[str, Any]]]:
    """Runs what is not finished under ``out`` of ``suite`` on Ray.

    Args:
        workers: CPUs of a Ray started here (ignored with ``address``).
        address: a running cluster to join (``"auto"`` or ``"host:port"``).
        device: where training runs and trained policies act (``"cpu"``, ``"cuda"``,
            ``"auto"``), resolved by each worker on its own machine.
        gpus_per_run: the share of a GPU each training run and evaluation asks Ray for.

    Returns:
        The evaluations, and one ``{"job", "env_id", "method", "seed", "error"}`` per task that
        failed.

    Raises:
        KeyboardInterrupt: after ``ray.shutdown``, which ends a local Ray and its workers, and
            on a cluster ends this job, whose tasks then stop.
    """
    import ray

    if address is None:
        ray.init(num_cpus=workers, include_dashboard=False, logging_level="ERROR")
    else:
        ray.init(address=address, logging_level="ERROR")
    try:
        evaluations = _finished(suite, out)
        # Workers started here run in folders of their own: they get out as an absolute path.
        pending = _submit(ray, suite, out.resolve(), address is None, device, gpus_per_run)
        return evaluations, _collect(ray, pending, evaluations, out, progress, suite.name)
    finally:
        ray.shutdown()


Pending = dict[Any, tuple[str, TaskPlan, str | None, int | None]]
"""A submitted task's reference -> ``(job, plan, method, seed)``."""


def _submit(
    ray: Any, suite: Suite, out: Path, here: bool, device: str, gpus_per_run: float
) -> Pending:
    """Submits every dataset and run not finished under ``out``: to workers working in
    ``out`` itself (``here``: a Ray started on this machine) or exchanging files with the
    driver (a cluster)."""
    job = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(_on_one_thread)
    run_job = job.options(num_gpus=gpus_per_run)
    pending: Pending = {}
    datasets = {}
    for plan in suite.tasks:
        path = dataset_path(plan, out)
        if path.exists():
            datasets[plan] = out if here else ray.put(read_files(out, [path]))
        else:
            made = (
                job.remote(local_dataset, plan, out) if here else job.remote(portable_dataset, plan)
            )
            datasets[plan] = made
            pending[made] = ("dataset", plan, None, None)
    for plan, method, seed in _unfinished(suite, out):
        variant, dataset = suite.variant(method), datasets[plan]
        if here:
            trained = run_job.remote(local_train, plan, method, seed, dataset, variant, device)
            scored = run_job.remote(
                local_evaluate, plan, method, seed, trained, device, suite.shifts
            )
        else:
            run_dir = run_path(plan, method, seed, out)
            run = read_files(out, [run_dir]) if run_dir.is_dir() else {}
            trained = run_job.remote(
                portable_train, plan, method, seed, variant, dataset, run, device
            )
            scored = run_job.remote(
                portable_evaluate, plan, method, seed, trained, device, suite.shifts
            )
        pending[trained] = ("train", plan, method, seed)
        pending[scored] = ("evaluate", plan, method, seed)
    return pending


def _finished(suite: Suite, out: Path) -> Evaluations:
    """The evaluations already under ``out``, with an empty entry for every method."""
    evaluations: Evaluations = {}
    for plan in suite.tasks:
        for method in suite.methods:
            scores = evaluations.setdefault((plan.env_id, method), {})
            for seed in suite.seeds:
                path = run_path(plan, method, seed, out) / EVAL_NAME
                if path.exists():
                    scores[seed] = _json(read_files(out, [path]))
    return evaluations


def _unfinished(suite: Suite, out: Path) -> list[tuple[TaskPlan, str, int]]:
    """``(plan, method, seed)`` of every run without its evaluation under ``out``."""
    return [
        (plan, method, seed)
        for plan in suite.tasks
        for method in suite.methods
        for seed in suite.seeds
        if not (run_path(plan, method, seed, out) / EVAL_NAME).exists()
    ]


def _collect(
    ray: Any,
    pending: Pending,
    evaluations: Evaluations,
    out: Path,
    progress: bool,
    name: str,
) -> list[dict[str, Any]]:
    """Writes each task's files under ``out`` as it finishes; returns the failures."""
    errors, remaining = [], list(pending)
    bar = tqdm(total=len(remaining), desc=f"reproduce {name}", unit="task", disable=not progress)
    try:
        while remaining:
            (ref,), remaining = ray.wait(remaining, num_returns=1)
            kind, plan, method, seed = pending[ref]
            bar.set_postfix_str(
                f"{plan.slug} {kind} {method or ''} {seed if seed is not None else ''}"
            )
            try:
                result = ray.get(ref)
            except ray.exceptions.RayError as error:
                errors.append(_failure(kind, plan, method, seed, error, out))
            else:
                if not isinstance(result, Path):  # a local job's result is its folder, out
                    write_files(out, result)
                if kind == "evaluate":
                    evaluations[(plan.env_id, method)][seed] = _json(result)
            bar.update()
    finally:
        bar.close()
    return errors


def _on_one_thread(job: Callable[..., Any], *arguments: Any) -> Any:
    """``job(*arguments)`` with torch on one thread, as ``mcgd train`` runs by default."""
    import torch

    torch.set_num_threads(1)
    return job(*arguments)


def _failure(
    kind: str, plan: TaskPlan, method: str | None, seed: int | None, error: Exception, out: Path
) -> dict[str, Any]:
    """The report entry of a failed task; its error is also written under ``out``."""
    folder = dataset_path(plan, out).parent if method is None else run_path(plan, method, seed, out)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{kind}.error.log").write_text(str(error))
    last_line = str(error).strip().splitlines()[-1] if str(error).strip() else type(error).__name__
    return {"job": kind, "env_id": plan.env_id, "method": method, "seed": seed, "error": last_line}


def _json(files: dict[str, bytes]) -> dict[str, Any]:
    import json

    (content,) = [value for name, value in files.items() if name.endswith(EVAL_NAME)]
    return json.loads(content)
