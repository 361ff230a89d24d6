"""A suite on Ray: every dataset, training run and evaluation is one Ray task (1 CPU, torch on
one thread), chained by object references: a training run waits for its dataset, an
evaluation for its run. Ray schedules them on the local cores (``workers``) or on a cluster
(``address``, from ``ray start --head`` and ``ray start --address ...`` on the other machines).

The tasks are the portable jobs of :mod:`mcgd_agent.experiments.suite_jobs`: each takes the
files it needs as bytes and returns the files it made, which the driver writes under ``--out``
as each task finishes, so nothing depends on the workers sharing the driver's file system and
an interrupted suite keeps everything finished. A worker process that dies in the middle of a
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
        return _run(ray, suite, out, progress, device, gpus_per_run)
    finally:
        ray.shutdown()


def _run(
    ray: Any, suite: Suite, out: Path, progress: bool, device: str, gpus_per_run: float
) -> tuple[Evaluations, list[dict]]:
    job = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(_on_one_thread)
    run_job = job.options(num_gpus=gpus_per_run)
    evaluations: Evaluations = {}
    pending: dict[Any, tuple[str, TaskPlan, str | None, int | None]] = {}
    datasets = {}
    for plan in suite.tasks:
        path = dataset_path(plan, out)
        if path.exists():
            datasets[plan] = ray.put(read_files(out, [path]))
        else:
            datasets[plan] = job.remote(portable_dataset, plan)
            pending[datasets[plan]] = ("dataset", plan, None, None)
    for plan in suite.tasks:
        for method in suite.methods:
            for seed in suite.seeds:
                run_dir = run_path(plan, method, seed, out)
                scores = evaluations.setdefault((plan.env_id, method), {})
                if (run_dir / EVAL_NAME).exists():
                    scores[seed] = _json(read_files(out, [run_dir / EVAL_NAME]))
                    continue
                run = read_files(out, [run_dir]) if run_dir.is_dir() else {}
                dataset = datasets[plan]
                variant = suite.variant(method)
                trained = run_job.remote(
                    portable_train, plan, method, seed, variant, dataset, run, device
                )
                scored = run_job.remote(
                    portable_evaluate, plan, method, seed, trained, device, suite.shifts
                )
                pending[trained] = ("train", plan, method, seed)
                pending[scored] = ("evaluate", plan, method, seed)
    return evaluations, _collect(ray, pending, evaluations, out, progress, suite.name)


def _collect(
    ray: Any,
    pending: dict[Any, tuple[str, TaskPlan, str | None, int | None]],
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
                files = ray.get(ref)
            except ray.exceptions.RayError as error:
                errors.append(_failure(kind, plan, method, seed, error, out))
            else:
                write_files(out, files)
                if kind == "evaluate":
                    evaluations[(plan.env_id, method)][seed] = _json(files)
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
