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
    ROBUSTNESS_NAME,
    dataset_path,
    local_dataset,
    local_evaluate,
    local_train,
    portable_dataset,
    portable_evaluate,
    portable_train,
    read_files,
    run_groups,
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
    stack_seeds: bool = False,
) -> tuple[Evaluations, list[dict[str, Any]]]:
    """Runs what is not finished under ``out`` of ``suite`` on Ray.

    Args:
        workers: CPUs of a Ray started here (ignored with ``address``).
        address: a running cluster to join (``"auto"`` or ``"host:port"``).
        device: where training runs and trained policies act (``"cpu"``, ``"cuda"``,
            ``"auto"``), resolved by each worker on its own machine.
        gpus_per_run: the share of a GPU each training run and evaluation asks Ray for.
        stack_seeds: train the seeds of a task and method as one stack in one Ray task.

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
        submitter = _Submitter(
            ray, suite, out.resolve(), address is None, device, gpus_per_run, stack_seeds
        )
        return evaluations, _collect(ray, submitter, evaluations, out, progress, suite.name)
    finally:
        ray.shutdown()


Pending = dict[Any, tuple[str, TaskPlan, str | None, tuple[int, ...]]]
"""A submitted task's reference -> ``(job, plan, method, seeds)``: a training's seeds (one, or
a stack's), an evaluation's one seed, a dataset's none."""


class _Submitter:
    """Submits a suite's datasets at once and its runs a few at a time: a run's training when a
    CPU is free for it, its evaluation with it. Ray starts the ready tasks in the order they
    became ready, so a finished run's evaluation starts before the next run's training and every
    finished run is kept under ``--out`` as it ends.

    Args:
        here: the workers work in ``out`` itself (a Ray started on this machine); otherwise
            they exchange files with the driver (a cluster).
    """

    def __init__(
        self,
        ray: Any,
        suite: Suite,
        out: Path,
        here: bool,
        device: str,
        gpus_per_run: float,
        stack_seeds: bool = False,
    ) -> None:
        self.job = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(_on_one_thread)
        self.run_job = self.job.options(num_gpus=gpus_per_run)
        self.ray, self.suite, self.out, self.here, self.device = ray, suite, out, here, device
        self.runs = run_groups(_unfinished(suite, out), stack_seeds)
        self.capacity = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.datasets: dict[TaskPlan, Any] = {}

    @property
    def tasks(self) -> int:
        """The datasets to make plus, per training to do, itself and its runs' evaluations."""
        missing = [plan for plan in self.suite.tasks if not dataset_path(plan, self.out).exists()]
        return len(missing) + sum(1 + len(seeds) for _, _, seeds in self.runs)

    def submit_datasets(self) -> Pending:
        """Submits every dataset missing under ``out``."""
        pending: Pending = {}
        for plan in self.suite.tasks:
            path = dataset_path(plan, self.out)
            if path.exists():
                self.datasets[plan] = (
                    self.out if self.here else self.ray.put(read_files(self.out, [path]))
                )
            else:
                arguments = (
                    (local_dataset, plan, self.out) if self.here else (portable_dataset, plan)
                )
                self.datasets[plan] = self.job.remote(*arguments)
                pending[self.datasets[plan]] = ("dataset", plan, None, ())
        return pending

    def submit_runs(self, training: int) -> Pending:
        """Submits trainings (each with its runs' evaluations) until ``capacity`` are
        training, counting the ``training`` ones already submitted."""
        pending: Pending = {}
        while self.runs and training < self.capacity:
            plan, method, seeds = self.runs.pop(0)
            trained, scored = self._submit_runs(plan, method, seeds)
            pending[trained] = ("train", plan, method, seeds)
            for seed, evaluation in zip(seeds, scored, strict=True):
                pending[evaluation] = ("evaluate", plan, method, (seed,))
            training += 1
        return pending

    def _submit_runs(
        self, plan: TaskPlan, method: str, seeds: tuple[int, ...]
    ) -> tuple[Any, list[Any]]:
        variant, dataset, device = self.suite.variant(method), self.datasets[plan], self.device
        shifts, severities = self.suite.shifts, self.suite.severities
        if self.here:
            trained = self.run_job.remote(
                local_train, plan, method, seeds, dataset, variant, device
            )
            job, given = local_evaluate, trained
        else:
            run_dirs = [run_path(plan, method, seed, self.out) for seed in seeds]
            runs = read_files(self.out, [run_dir for run_dir in run_dirs if run_dir.is_dir()])
            trained = self.run_job.remote(
                portable_train, plan, method, seeds, variant, dataset, runs, device
            )
            job, given = portable_evaluate, trained
        scored = [
            self.run_job.remote(job, plan, method, seed, given, device, shifts, severities)
            for seed in seeds
        ]
        return trained, scored


def _finished(suite: Suite, out: Path) -> Evaluations:
    """The evaluations already under ``out``, with an empty entry for every method."""
    evaluations: Evaluations = {(plan.env_id, method): {} for plan, method, _ in suite.runs()}
    for plan, method, seed in suite.runs():
        path = run_path(plan, method, seed, out) / EVAL_NAME
        if path.exists():
            evaluations[(plan.env_id, method)][seed] = _json(read_files(out, [path]))
    return evaluations


def _unfinished(suite: Suite, out: Path) -> list[tuple[TaskPlan, str, int]]:
    """``(plan, method, seed)`` of every run without its evaluations under ``out``."""
    names = (EVAL_NAME, ROBUSTNESS_NAME) if suite.severities else (EVAL_NAME,)
    return [
        (plan, method, seed)
        for plan, method, seed in suite.runs()
        if not all((run_path(plan, method, seed, out) / name).exists() for name in names)
    ]


def _collect(
    ray: Any,
    submitter: _Submitter,
    evaluations: Evaluations,
    out: Path,
    progress: bool,
    name: str,
) -> list[dict[str, Any]]:
    """Submits the suite's tasks, writes each task's files under ``out`` as it finishes and
    submits the next run when a training ends; returns the failures."""
    errors = []
    bar = tqdm(total=submitter.tasks, desc=f"reproduce {name}", unit="task", disable=not progress)
    pending = {**submitter.submit_datasets(), **submitter.submit_runs(training=0)}
    remaining = list(pending)
    try:
        while remaining:
            (ref,), remaining = ray.wait(remaining, num_returns=1)
            kind, plan, method, seeds = pending[ref]
            if kind == "train":
                training = sum(pending[other][0] == "train" for other in remaining)
                more = submitter.submit_runs(training)
                pending.update(more)
                remaining += list(more)
            bar.set_postfix_str(f"{plan.slug} {kind} {method or ''} {' '.join(map(str, seeds))}")
            try:
                result = ray.get(ref)
            except ray.exceptions.RayError as error:
                errors.append(_failure(kind, plan, method, seeds, error, out))
            else:
                if not submitter.here:  # local jobs wrote their files under out themselves
                    write_files(out, result)
                if kind == "evaluate":
                    evaluations[(plan.env_id, method)][seeds[0]] = _json(result)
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
    kind: str,
    plan: TaskPlan,
    method: str | None,
    seeds: tuple[int, ...],
    error: Exception,
    out: Path,
) -> dict[str, Any]:
    """The report entry of a failed task; its error is also written under ``out`` (in each of
    its runs' folders)."""
    folders = (
        [dataset_path(plan, out).parent]
        if method is None
        else [run_path(plan, method, seed, out) for seed in seeds]
    )
    for folder in folders:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{kind}.error.log").write_text(str(error))
    last_line = str(error).strip().splitlines()[-1] if str(error).strip() else type(error).__name__
    seed = None if not seeds else seeds[0] if len(seeds) == 1 else list(seeds)
    return {"job": kind, "env_id": plan.env_id, "method": method, "seed": seed, "error": last_line}


def _json(files: dict[str, bytes]) -> dict[str, Any]:
    import json

    (content,) = [value for name, value in files.items() if name.endswith(EVAL_NAME)]
    return json.loads(content)
