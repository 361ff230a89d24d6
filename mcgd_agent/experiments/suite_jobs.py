"""The three jobs of a suite, each on a folder laid out like ``--out``: generating a task's
dataset, training one method with one seed (or with several as one stack), and scoring a
trained run under the shifts.

A job run in this process, or by a worker of a Ray started here (``local_*``), works in
``--out`` itself, so a run stopped in the middle keeps its last checkpoint there. A job run on a
cluster (``portable_*``) takes the files it needs as bytes, works in a temporary folder of its
own and returns the files it made, so the driver writes every artefact under ``--out`` whether
or not the workers share its file system (:mod:`mcgd_agent.experiments.ray_suite`).

``Files`` map a path relative to the folder (``"spread/expert.h5"``) to the file's bytes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import json
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mcgd_agent.experiments.suites import Suite, TaskPlan, Variant
from mcgd_envs.evaluation import SHIFTS

EVAL_NAME = "shift-eval.json"
EVALUATION_SEED_OFFSET = 1_000_000
"""A run of training seed ``s`` is scored with evaluation seed ``s + EVALUATION_SEED_OFFSET``
(its episodes start from world seeds ``(s + offset) * episodes`` on), so its start states are
never those of the dataset's episodes (world seeds ``0 .. episodes - 1`` from the suite's
generation seed 0). Scored on the data's own start states, a policy that learned the
behaviour at those states is scored on it: on Spread medium-replay, whose first episodes come
from its worst snapshot, BC's seed-0 evaluation gave 190.0 there and 262.5 on unseen starts."""
ROBUSTNESS_NAME = "robustness.json"
"""A run's robustness curves (:func:`mcgd_envs.robustness.evaluate_severities`), where its
suite grades severities."""
Files = dict[str, bytes]


def dataset_path(plan: TaskPlan, root: Path) -> Path:
    """Where ``plan``'s dataset lies under ``root``."""
    return root / plan.slug / f"{plan.quality}.h5"


def run_path(plan: TaskPlan, method: str, seed: int, root: Path) -> Path:
    """The run directory of ``method`` with ``seed`` on ``plan``'s task under ``root``."""
    return root / plan.slug / f"{method}-seed{seed}"


def make_dataset(plan: TaskPlan, root: Path, progress: bool = False) -> Path:
    """``plan``'s dataset under ``root``, generated unless it is there (files are written
    atomically, so a file there is complete)."""
    from data_tools.generation.generate import generate, generate_command

    path = dataset_path(plan, root)
    if path.exists():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    arguments = (plan.env_id, plan.quality, plan.dataset_episodes, 0, path)
    command = generate_command(*arguments)
    return generate(*arguments, progress=progress, created_by=command)


def train(
    plan: TaskPlan,
    method: str,
    seeds: tuple[int, ...],
    root: Path,
    variant: Variant,
    device: str = "cpu",
) -> list[Path]:
    """Trains ``method`` with each of ``seeds`` on ``plan``'s dataset under ``root`` up to the
    plan's steps on ``device`` (:func:`mcgd_agent.base.device.resolve_device`), resuming the
    runs that are there; returns the run directories. Several seeds at one step train as one
    stack (:class:`~mcgd_agent.training.seed_stack_trainer.SeedStackTrainer`), seeds at other
    steps one after another. The config is ``variant``'s algorithm's default for the task
    (:meth:`~mcgd_agent.training.algorithms.Algorithm.default_config`) with ``variant``'s
    fields."""
    from mcgd_agent.training.seed_stack_trainer import SeedStackTrainer

    trainers = [_trainer(plan, method, seed, root, variant, device) for seed in seeds]
    waiting = [trainer for trainer in trainers if trainer.step < plan.train_steps]
    together = len(waiting) > 1 and len({trainer.step for trainer in waiting}) == 1
    for run in [SeedStackTrainer(waiting)] if together else waiting:
        if not run.train(progress=False):
            raise KeyboardInterrupt
    return [run_path(plan, method, seed, root) for seed in seeds]


def _trainer(
    plan: TaskPlan, method: str, seed: int, root: Path, variant: Variant, device: str
) -> Any:
    """The trainer of one run: resumed from its checkpoint under ``root``, or new."""
    from mcgd_agent.base.checkpoint import CHECKPOINT_NAME
    from mcgd_agent.training.algorithms import algorithm
    from mcgd_agent.training.config import TrainConfig
    from mcgd_agent.training.trainer import Trainer

    dataset, run_dir = dataset_path(plan, root), run_path(plan, method, seed, root)
    if (run_dir / CHECKPOINT_NAME).exists():
        trainer = Trainer.resume(dataset, run_dir, device=device)
        print(f"seed {seed}: resumed from the checkpoint of step {trainer.step}")
        return trainer
    train_config = TrainConfig(
        steps=plan.train_steps,
        seed=seed,
        eval_every=plan.eval_every,
        eval_episodes=plan.eval_episodes,
        checkpoint_every=min(plan.checkpoint_every, plan.train_steps),
    )
    base_config = algorithm(variant.algo).default_config(plan.env_id, plan.quality)
    algo_config = dataclasses.replace(base_config, **variant.config)
    return Trainer(dataset, run_dir, variant.algo, train_config, algo_config, device=device)


def run_groups(
    runs: list[tuple[TaskPlan, str, int]], stack_seeds: bool
) -> list[tuple[TaskPlan, str, tuple[int, ...]]]:
    """``runs`` as the groups that train together: with ``stack_seeds`` the seeds of one task
    and method (in their order), else each run alone."""
    if not stack_seeds:
        return [(plan, method, (seed,)) for plan, method, seed in runs]
    groups: dict[tuple[TaskPlan, str], list[int]] = {}
    for plan, method, seed in runs:
        groups.setdefault((plan, method), []).append(seed)
    return [(plan, method, tuple(seeds)) for (plan, method), seeds in groups.items()]


def evaluate(
    plan: TaskPlan,
    method: str,
    seed: int,
    root: Path,
    device: str = "cpu",
    shifts: tuple[str, ...] = SHIFTS,
    severities: tuple[float, ...] = (),
) -> dict[str, Any]:
    """The run's :func:`~mcgd_envs.evaluation.evaluate_under_shifts` results under ``shifts``
    (evaluation seed ``seed + EVALUATION_SEED_OFFSET``, the policy acting on ``device``), read from
    ``shift-eval.json`` beside the run or made and written there; with ``severities``, its
    robustness curves along them too (``robustness.json``, made once the same way)."""
    from mcgd_agent.experiments.evaluation import known_reference_returns
    from mcgd_agent.training.algorithms import load_policy
    from mcgd_envs.evaluation import evaluate_under_shifts
    from mcgd_envs.robustness import evaluate_severities

    run_dir = run_path(plan, method, seed, root)

    @functools.cache
    def policy() -> Any:  # read once, and only where an evaluation is still to be made
        return load_policy(run_dir, seed=seed, device=device)

    scoring = dict(
        episodes=plan.eval_episodes,
        seeds=(seed + EVALUATION_SEED_OFFSET,),
        reference_returns=known_reference_returns(plan.env_id),
        policy_name=f"{method} ({run_dir.relative_to(root)})",
    )
    if severities:
        graded = tuple(shift for shift in shifts if shift != "none")
        _made_once(
            run_dir / ROBUSTNESS_NAME,
            lambda: evaluate_severities(
                plan.env_id, policy(), severities, shifts=graded, **scoring
            ),
        )
    return _made_once(
        run_dir / EVAL_NAME,
        lambda: evaluate_under_shifts(plan.env_id, policy(), shifts=shifts, **scoring),
    )


def _made_once(path: Path, make: Any) -> dict[str, Any]:
    """The JSON at ``path``, or ``make()``'s results written there atomically."""
    from data_tools.common.atomic import write_atomically

    if path.exists():
        return json.loads(path.read_text())
    results = make()
    text = json.dumps(results, indent=2) + "\n"
    write_atomically(path, lambda temporary: Path(temporary).write_text(text))
    return results


def robustness_of_runs(plan: TaskPlan, suite: Suite, root: Path) -> dict[str, dict[str, Any]]:
    """``{method: {shift: summary}}``: the robustness scores of every run of ``plan``'s task
    under ``root`` that has its ``robustness.json``, summarised over the method's seeds as the
    suite's scores are (:func:`mcgd_envs.evaluation.summarize`), with ``"curve"``: the mean
    over those runs of the return at each severity, and ``"points"``: at each severity, the
    summary over runs of their mean returns (what :func:`robustness_pictures` draws)."""
    from mcgd_envs.evaluation import summarize

    by_method: dict[str, dict[str, Any]] = {}
    for method in suite.methods:
        paths = [run_path(plan, method, seed, root) / ROBUSTNESS_NAME for seed in suite.seeds]
        runs = [json.loads(path.read_text()) for path in paths if path.exists()]
        if runs:
            by_method[method] = {
                shift: summarize([run["robustness"][shift]["per_seed"][0] for run in runs])
                | {
                    "curve": _mean_curve([run["curves"][shift] for run in runs]),
                    "points": [
                        summarize([point["mean"] for point in points])
                        for points in zip(*(run["curves"][shift] for run in runs))
                    ],
                }
                for shift in runs[0]["robustness"]
            }
    return by_method


def robustness_pictures(results: Mapping[str, Any], root: Path) -> list[Path]:
    """Draws, for every task of a suite's ``results`` that grades severities, each method's
    robustness curves (IQM over its seeds' mean returns at each severity, with the 95 %
    interval as a band; :func:`mcgd_envs.robustness.plot_robustness`) into
    ``root/<task>/robustness.png``; returns the pictures' paths."""
    from data_tools.common.atomic import write_atomically
    from mcgd_envs.robustness import METADATA, plot_robustness, severity_grid

    pictures = []
    for env_id, task in results["tasks"].items():
        if not task.get("robustness"):
            continue
        grid = severity_grid(results["severities"])  # the runs' grid: 0 first
        by_method = {
            method: {
                "severities": grid,
                "curves": {shift: summary["points"] for shift, summary in shifts.items()},
                "robustness": shifts,
                METADATA: {"env_id": env_id},
            }
            for method, shifts in task["robustness"].items()
        }
        path = root / TaskPlan(**task["plan"]).slug / "robustness.png"
        write_atomically(
            path, lambda temporary, curves=by_method: plot_robustness(curves, temporary)
        )
        pictures.append(path)
    return pictures


def _mean_curve(curves: list[list[Mapping[str, Any]]]) -> list[float]:
    """The mean over runs of each severity's mean return."""
    return [sum(point["mean"] for point in points) / len(points) for points in zip(*curves)]


def read_files(root: Path, paths: list[Path]) -> Files:
    """The files ``paths`` (files, or folders read whole) as ``Files`` relative to ``root``."""
    files = {}
    for path in paths:
        for file in sorted(path.rglob("*")) if path.is_dir() else [path]:
            if file.is_file():
                files[file.relative_to(root).as_posix()] = file.read_bytes()
    return files


def write_files(root: Path, files: Mapping[str, bytes]) -> None:
    """Writes ``files`` under ``root``, each atomically."""
    from data_tools.common.atomic import write_atomically

    for name, content in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(path, lambda temporary, content=content: temporary.write_bytes(content))


def local_dataset(plan: TaskPlan, root: Path) -> Path:
    """:func:`make_dataset` in ``root`` itself, logged; returns ``root``, which the task's runs
    take as theirs, so Ray starts them once the dataset is there."""
    with _logged(root, [plan.slug], "dataset"):
        make_dataset(plan, root)
    return root


def local_train(
    plan: TaskPlan,
    method: str,
    seeds: tuple[int, ...],
    root: Path,
    variant: Variant,
    device: str = "cpu",
) -> Path:
    """:func:`train` in ``root`` itself, logged in every run directory; returns ``root`` for
    the runs' evaluations."""
    folders = [run_path(plan, method, seed, root).relative_to(root).as_posix() for seed in seeds]
    with _logged(root, folders, "train"):
        train(plan, method, seeds, root, variant, device)
    return root


def local_evaluate(
    plan: TaskPlan,
    method: str,
    seed: int,
    root: Path,
    device: str = "cpu",
    shifts: tuple[str, ...] = SHIFTS,
    severities: tuple[float, ...] = (),
) -> Files:
    """:func:`evaluate` in ``root`` itself, logged; ``shift-eval.json`` (and
    ``robustness.json``) as ``Files``."""
    run_dir = run_path(plan, method, seed, root)
    with _logged(root, [run_dir.relative_to(root).as_posix()], "evaluate"):
        evaluate(plan, method, seed, root, device, shifts, severities)
    made = [run_dir / name for name in (EVAL_NAME, ROBUSTNESS_NAME) if (run_dir / name).exists()]
    return read_files(root, made)


def portable_dataset(plan: TaskPlan) -> Files:
    """:func:`local_dataset` in a temporary folder; its file and log."""
    with tempfile.TemporaryDirectory() as folder:
        root = local_dataset(plan, Path(folder))
        return read_files(root, [dataset_path(plan, root), root / plan.slug / "dataset.log"])


def portable_train(
    plan: TaskPlan,
    method: str,
    seeds: tuple[int, ...],
    variant: Variant,
    dataset: Files,
    runs: Files,
    device: str = "cpu",
) -> Files:
    """:func:`local_train` in a temporary folder holding ``dataset`` and the runs so far
    (``runs``, maybe empty); the run directories' files, their logs included."""
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        write_files(root, {**dataset, **runs})
        local_train(plan, method, seeds, root, variant, device)
        return read_files(root, [run_path(plan, method, seed, root) for seed in seeds])


def portable_evaluate(
    plan: TaskPlan,
    method: str,
    seed: int,
    run: Files,
    device: str = "cpu",
    shifts: tuple[str, ...] = SHIFTS,
    severities: tuple[float, ...] = (),
) -> Files:
    """:func:`local_evaluate` in a temporary folder holding the run; its evaluations and
    log."""
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        write_files(root, run)
        files = local_evaluate(plan, method, seed, root, device, shifts, severities)
        log = run_path(plan, method, seed, root) / "evaluate.log"
        return {**files, **read_files(root, [log])}


@contextlib.contextmanager
def _logged(root: Path, folders: list[str], job: str):
    """Captures the job's prints into ``root/<folder>/<job>.log`` for each of ``folders``
    (kept if the job fails too)."""
    log = io.StringIO()
    try:
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            yield
    finally:
        for folder in folders:
            path = root / folder / f"{job}.log"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(log.getvalue())
