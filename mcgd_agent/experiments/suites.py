"""What ``mcgd reproduce`` runs: suites of tasks, methods and seeds, and suite files (JSON) that
name config variants of a method, as a sweep does."""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcgd_envs.evaluation import SHIFTS


@dataclass(frozen=True)
class TaskPlan:
    """One task of a suite.

    Attributes:
        env_id: the environment.
        quality: the behaviour level the dataset is generated from.
        dataset_episodes: episodes in the dataset.
        train_steps: gradient steps of every method.
        eval_episodes: evaluation episodes per seed and shift.
        eval_every: steps between the standard-world evaluations a run logs in its
            ``progress.jsonl`` (its learning curve, ``mcgd plot curves``); 0: none.
        checkpoint_every: steps between a run's checkpoints; a suite stopped in the middle of
            a run that trains in ``--out`` resumes it from the last one.
    """

    env_id: str
    quality: str
    dataset_episodes: int
    train_steps: int
    eval_episodes: int
    eval_every: int = 0
    checkpoint_every: int = 1000

    @property
    def slug(self) -> str:
        """``"spread"`` for ``"mcgd/Spread-v0"``: the task's folder name."""
        return self.env_id.split("/")[-1].removesuffix("-v0").lower()


@dataclass(frozen=True)
class Variant:
    """How one method of a suite trains.

    Attributes:
        algo: the algorithm (:data:`mcgd_agent.training.algorithms.ALGORITHMS`).
        config: config fields changed from the algorithm's defaults.
    """

    algo: str
    config: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Suite:
    """Tasks, methods and seeds of one reproduction.

    Attributes:
        name: ``"quick"``, ``"standard"``, ``"full"``, ``"mixed"``, or a suite file's own
            name.
        tasks: the tasks, in report order.
        methods: names of algorithms (:data:`mcgd_agent.training.algorithms.ALGORITHMS`) or of
            ``variants``, MCGD first; each names its run folders and its rows in the report.
        seeds: training (and evaluation) seeds.
        variants: methods that are an algorithm with a changed config (a sweep's points).
        severities: where given, every finished run is also scored along this severity grid
            of each shift of ``shifts`` (its robustness curve and score,
            :mod:`mcgd_envs.robustness`; ``robustness.json`` beside the run).
        shifts: the worlds every run is scored in (a sweep that chooses hyper-parameters
            scores the standard world only, ``("none",)``).
    """

    name: str
    tasks: tuple[TaskPlan, ...]
    methods: tuple[str, ...]
    seeds: tuple[int, ...]
    variants: Mapping[str, Variant] = field(default_factory=dict)
    shifts: tuple[str, ...] = SHIFTS
    severities: tuple[float, ...] = ()

    def variant(self, method: str) -> Variant:
        """How ``method`` trains: its variant, or the algorithm of that name with its
        defaults."""
        return self.variants.get(method, Variant(method))

    def runs(self) -> list[tuple[TaskPlan, str, int]]:
        """``(plan, method, seed)`` of every run, task by task, method by method."""
        return [
            (plan, method, seed)
            for plan in self.tasks
            for method in self.methods
            for seed in self.seeds
        ]


METHODS = ("mcgd", "diffusion-ql", "omar", "matd3bc", "bc")

ROBUSTNESS_SEVERITIES = (0.25, 0.5, 1.0, 1.5, 2.0)
"""The severity grid a suite's runs are scored along where it grades them (the ``mixed``
suite): below, at and beyond the shifted worlds, within every task's limits (MPE's three
agents allow a dropout of two)."""

SUITES = {
    "quick": Suite(
        "quick",
        (
            TaskPlan("mcgd/Spread-v0", "expert", 1000, 2000, 20),
            TaskPlan("mcgd/HalfCheetah-2x3-v0", "good", 20, 2000, 3),
        ),
        METHODS,
        (0, 1),
    ),
    "standard": Suite(
        "standard",
        (
            TaskPlan("mcgd/Spread-v0", "expert", 4000, 10_000, 50, eval_every=1000),
            TaskPlan("mcgd/Tag-v0", "expert", 4000, 10_000, 50, eval_every=1000),
            TaskPlan("mcgd/World-v0", "expert", 4000, 10_000, 50, eval_every=1000),
            TaskPlan("mcgd/HalfCheetah-2x3-v0", "good", 100, 10_000, 10, eval_every=1000),
        ),
        METHODS,
        (0, 1, 2),
    ),
    "full": Suite(
        "full",
        (
            TaskPlan("mcgd/Spread-v0", "expert", 4000, 20_000, 50),
            TaskPlan("mcgd/Tag-v0", "expert", 4000, 20_000, 50),
            TaskPlan("mcgd/World-v0", "expert", 4000, 20_000, 50),
            TaskPlan("mcgd/HalfCheetah-2x3-v0", "good", 100, 20_000, 10),
            TaskPlan("mcgd/Ant-2x4-v0", "good", 100, 20_000, 10),
            TaskPlan("mcgd/Ant-4x2-v0", "good", 100, 20_000, 10),
        ),
        METHODS,
        (0, 1, 2, 3, 4),
    ),
    "mixed": Suite(
        "mixed",
        (
            TaskPlan("mcgd/Spread-v0", "medium-replay", 1000, 10_000, 50, eval_every=1000),
            TaskPlan("mcgd/Tag-v0", "medium-replay", 1000, 10_000, 50, eval_every=1000),
            TaskPlan("mcgd/World-v0", "medium-replay", 1000, 10_000, 50, eval_every=1000),
            TaskPlan("mcgd/HalfCheetah-2x3-v0", "medium", 200, 20_000, 10, eval_every=2000),
        ),
        METHODS,
        (0, 1, 2),
        severities=ROBUSTNESS_SEVERITIES,
    ),
}
"""The quick suite finishes within an hour on 2 cores; the standard one is the paper's Table 2
(its MPE tasks on expert data, HalfCheetah 2x3 on good data), and every run logs its learning
curve (an evaluation every 1,000 steps); the full one covers the six tasks. The mixed one is
the paper's Tables 7 and 8 with the shifts: imperfect data (MPE medium-replay, HalfCheetah 2x3
medium), where offline RL has something to improve on; HalfCheetah trains for 20,000 steps,
where MATD3+BC's curve has settled (docs/agent.md, "On imperfect data"), and every run is
also scored along :data:`ROBUSTNESS_SEVERITIES` (its robustness curves)."""


def load_suite(path: Path) -> Suite:
    """The suite a JSON file describes: ``{"name", "methods", "seeds", "tasks": [{"env_id",
    "quality", "dataset_episodes", "train_steps", "eval_episodes", "eval_every"?,
    "checkpoint_every"?}, ...],
    "variants"?: {name: {"algo", "config"}}, "shifts"?: [...], "severities"?: [...]}``
    (``?``: optional).

    Raises:
        ValueError: one line naming the file and the field that is missing, unknown or of the
            wrong type, an unknown method, algorithm, config field, shift or environment id.
    """
    from mcgd_envs import registered_ids

    try:
        values = json.loads(Path(path).read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"suite file '{path}' is not JSON ({error}).") from None
    _check_fields(
        path,
        "the suite",
        values,
        {"name": str, "methods": list, "seeds": list, "tasks": list},
        optional={"variants": dict, "shifts": list, "severities": list},
    )
    _check_name(path, "name", values["name"])
    for name in values.get("variants", {}):
        _check_name(path, f"variant name {name!r}", name)
    variants = {
        name: _variant(path, name, entry) for name, entry in values.get("variants", {}).items()
    }
    _check_methods(path, values["methods"], variants)
    if not values["seeds"] or not all(type(seed) is int and seed >= 0 for seed in values["seeds"]):
        raise ValueError(f"suite file '{path}': seeds must be a list of integers >= 0.")
    shifts = tuple(values.get("shifts", SHIFTS))
    if not shifts or not set(shifts) <= set(SHIFTS) or len(set(shifts)) < len(shifts):
        raise ValueError(
            f"suite file '{path}': shifts {list(shifts)} must be distinct names of {list(SHIFTS)}."
        )
    severities = values.get("severities", [])
    valid = all(type(s) in (int, float) and 0 <= s < float("inf") for s in severities)
    if not valid or any(b <= a for a, b in zip(severities, severities[1:])):
        raise ValueError(
            f"suite file '{path}': severities {severities} must be increasing numbers >= 0."
        )
    if severities and set(shifts) <= {"none"}:
        raise ValueError(
            f"suite file '{path}': severities grade the shifted worlds, but shifts is "
            f"{list(shifts)}; add 'attribute' or 'dropout'."
        )
    plans = []
    for index, task in enumerate(values["tasks"]):
        where = f"tasks[{index}]"
        _check_fields(path, where, task, _PLAN_TYPES, optional=_OPTIONAL_PLAN_TYPES)
        _check_name(path, f"{where}.quality", task["quality"])
        if task["env_id"] not in registered_ids():
            raise ValueError(f"suite file '{path}': {where}.env_id {task['env_id']!r} is unknown.")
        _check_task_env(path, where, task["env_id"], task["quality"])
        for name in ("dataset_episodes", "train_steps", "eval_episodes"):
            if task[name] < 1:
                raise ValueError(f"suite file '{path}': {where}.{name} must be at least 1.")
        if task.get("eval_every", 0) < 0:
            raise ValueError(f"suite file '{path}': {where}.eval_every must be 0 or more.")
        if task.get("checkpoint_every", 1) < 1:
            raise ValueError(f"suite file '{path}': {where}.checkpoint_every must be at least 1.")
        plans.append(TaskPlan(**task))
    if not plans:
        raise ValueError(f"suite file '{path}': tasks is empty; give at least one task.")
    env_ids = [plan.env_id for plan in plans]
    if len(set(env_ids)) < len(env_ids):
        raise ValueError(
            f"suite file '{path}': tasks {env_ids} name an environment twice; its runs would "
            "share folders. Put the second one in a suite file of its own."
        )
    return Suite(
        values["name"],
        tuple(plans),
        tuple(values["methods"]),
        tuple(values["seeds"]),
        variants,
        shifts,
        tuple(float(severity) for severity in severities),
    )


SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
"""What a name in a suite file that becomes part of a path (the suite's name, a variant's, a
quality) may be: letters, digits, ``.``, ``_`` and ``-``, starting with a letter or digit, at
most 64 characters; so no name leaves ``--out`` (``..``, ``/``, an absolute path)."""


def _check_name(path: Path, where: str, name: str) -> None:
    """Raises ValueError unless ``name`` matches :data:`SAFE_NAME`."""
    if not SAFE_NAME.fullmatch(name):
        raise ValueError(
            f"suite file '{path}': {where} {name!r} is not a safe name; use letters, digits, "
            "'.', '_' and '-' (starting with a letter or digit, at most 64 characters)."
        )


def _check_task_env(path: Path, where: str, env_id: str, quality: str) -> None:
    """Raises ValueError for a shifted env id (a suite shifts the standard world itself) or a
    quality the task has no behaviour policies for."""
    from data_tools.behavior.levels import levels_of
    from mcgd_envs.registry import spec

    if "shift" in spec(env_id).kwargs:
        raise ValueError(
            f"suite file '{path}': {where}.env_id {env_id!r} is a shifted world; name the "
            "standard one (e.g. 'mcgd/Spread-v0'): a suite trains there and scores every shift "
            "in 'shifts'."
        )
    if quality not in levels_of(env_id):
        raise ValueError(
            f"suite file '{path}': {where}.quality {quality!r} is not a level of {env_id}; "
            f"choose one of {list(levels_of(env_id))}."
        )


def _variant(path: Path, name: str, entry: Any) -> Variant:
    """The variant ``name`` of a suite file, its algorithm and config fields checked."""
    from data_tools.common.config_arguments import check_field_types
    from mcgd_agent.training.algorithms import ALGORITHMS

    where = f"variants.{name}"
    _check_fields(path, where, entry, {"algo": str, "config": dict})
    if entry["algo"] not in ALGORITHMS:
        raise ValueError(
            f"suite file '{path}': {where}.algo {entry['algo']!r} is not an algorithm; choose "
            f"from {sorted(ALGORITHMS)}."
        )
    config_class = ALGORITHMS[entry["algo"]].config_class
    fields = {config_field.name for config_field in dataclasses.fields(config_class)}
    if unknown := sorted(set(entry["config"]) - fields):
        raise ValueError(
            f"suite file '{path}': {where}.config has fields {unknown} that {entry['algo']} "
            "does not have ('mcgd train --help' lists them)."
        )
    try:
        check_field_types(entry["config"], f"suite file '{path}', {where}.config", config_class)
        config_class(**entry["config"])
    except (TypeError, ValueError) as error:
        raise ValueError(str(error).rstrip(".") + f" (suite file '{path}', {where}).") from None
    return Variant(entry["algo"], entry["config"])


def _check_methods(path: Path, methods: list, variants: Mapping[str, Variant]) -> None:
    """Raises ValueError unless every method is an algorithm or a variant, once each."""
    from mcgd_agent.training.algorithms import ALGORITHMS

    unknown = [method for method in methods if method not in ALGORITHMS and method not in variants]
    if unknown or not methods:
        raise ValueError(
            f"suite file '{path}': methods {unknown or '[]'} are neither algorithms nor "
            f"variants; choose from {sorted(ALGORITHMS)} or name a variant in 'variants'."
        )
    if len(set(methods)) < len(methods):
        raise ValueError(f"suite file '{path}': methods {methods} name a method twice.")


_OPTIONAL_PLAN_TYPES = {"eval_every": int, "checkpoint_every": int}
_PLAN_TYPES = {
    plan_field.name: plan_field.type
    for plan_field in dataclasses.fields(TaskPlan)
    if plan_field.name not in _OPTIONAL_PLAN_TYPES
}
_TYPES = {"str": str, "int": int, "list": list, "dict": dict}


def _check_fields(
    path: Path,
    where: str,
    values: Any,
    types: Mapping[str, Any],
    optional: Mapping[str, Any] | None = None,
) -> None:
    """Raises ValueError unless ``values`` is an object with exactly the fields ``types``
    names, and any of ``optional``, each of its type (``bool`` is no ``int``)."""
    optional = optional or {}
    if not isinstance(values, dict):
        raise ValueError(f"suite file '{path}': {where} must be a JSON object.")
    missing = sorted(set(types) - set(values))
    unknown = sorted(set(values) - set(types) - set(optional))
    if missing or unknown:
        raise ValueError(
            f"suite file '{path}': {where} has missing field(s) {missing} and unknown field(s) "
            f"{unknown}; its fields are {sorted(types)}"
            + (f", optionally {sorted(optional)}." if optional else ".")
        )
    for name, wanted in {**types, **optional}.items():
        if name not in values:
            continue
        kind = _TYPES.get(wanted, wanted) if isinstance(wanted, str) else wanted
        if type(values[name]) is not kind:
            raise ValueError(
                f"suite file '{path}': {where}.{name} must be {kind.__name__}, got "
                f"{values[name]!r}."
            )
