"""What ``mcgd reproduce`` runs: suites of tasks, methods and seeds, and the config changes of
short runs."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class TaskPlan:
    """One task of a suite.

    Attributes:
        env_id: the environment.
        quality: the behaviour level the dataset is generated from.
        dataset_episodes: episodes in the dataset.
        train_steps: gradient steps of every method.
        eval_episodes: evaluation episodes per seed and shift.
    """

    env_id: str
    quality: str
    dataset_episodes: int
    train_steps: int
    eval_episodes: int

    @property
    def slug(self) -> str:
        """``"spread"`` for ``"mcgd/Spread-v0"``: the task's folder name."""
        return self.env_id.split("/")[-1].removesuffix("-v0").lower()


@dataclass(frozen=True)
class Suite:
    """Tasks, methods and seeds of one reproduction.

    Attributes:
        name: ``"quick"``, ``"standard"``, ``"full"``, or a suite file's own name.
        tasks: the tasks, in report order.
        methods: algorithm names of :data:`mcgd_agent.training.algorithms.ALGORITHMS`, MCGD first.
        seeds: training (and evaluation) seeds.
    """

    name: str
    tasks: tuple[TaskPlan, ...]
    methods: tuple[str, ...]
    seeds: tuple[int, ...]


METHODS = ("mcgd", "diffusion-ql", "omar", "matd3bc", "bc")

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
            TaskPlan("mcgd/Spread-v0", "expert", 4000, 10_000, 50),
            TaskPlan("mcgd/Tag-v0", "expert", 4000, 10_000, 50),
            TaskPlan("mcgd/World-v0", "expert", 4000, 10_000, 50),
            TaskPlan("mcgd/HalfCheetah-2x3-v0", "good", 100, 10_000, 10),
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
}
"""The quick suite finishes within an hour on 2 cores; the standard one is the paper's Table 2
(its MPE tasks on expert data, HalfCheetah 2x3 on good data); the full one covers the six
tasks."""

SHORT_RUN_CONFIGS: dict[str, dict[str, Any]] = {
    "mcgd": {"denoiser_lr": 1e-3, "critic_lr": 1e-3},
}
"""Config fields changed from the defaults for runs of thousands rather than 10^5 steps (the
paper's 2e-4 learning rate needs far more steps than a suite can afford on a CPU)."""


def load_suite(path: Path) -> Suite:
    """The suite a JSON file describes: ``{"name", "methods", "seeds", "tasks": [{"env_id",
    "quality", "dataset_episodes", "train_steps", "eval_episodes"}, ...]}``.

    Raises:
        ValueError: one line naming the file and the field that is missing, unknown or of the
            wrong type, or an unknown method or environment id.
    """
    from mcgd_agent.training.algorithms import ALGORITHMS
    from mcgd_envs import registered_ids

    try:
        values = json.loads(Path(path).read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"suite file '{path}' is not JSON ({error}).") from None
    _check_fields(
        path, "the suite", values, {"name": str, "methods": list, "seeds": list, "tasks": list}
    )
    unknown = [method for method in values["methods"] if method not in ALGORITHMS]
    if unknown or not values["methods"]:
        raise ValueError(
            f"suite file '{path}': methods {unknown or '[]'} are not algorithms; choose from "
            f"{sorted(ALGORITHMS)}."
        )
    if not values["seeds"] or not all(type(seed) is int and seed >= 0 for seed in values["seeds"]):
        raise ValueError(f"suite file '{path}': seeds must be a list of integers >= 0.")
    plans = []
    for index, task in enumerate(values["tasks"]):
        where = f"tasks[{index}]"
        _check_fields(path, where, task, {field.name: field.type for field in _PLAN_FIELDS})
        if task["env_id"] not in registered_ids():
            raise ValueError(f"suite file '{path}': {where}.env_id {task['env_id']!r} is unknown.")
        for name in ("dataset_episodes", "train_steps", "eval_episodes"):
            if task[name] < 1:
                raise ValueError(f"suite file '{path}': {where}.{name} must be at least 1.")
        plans.append(TaskPlan(**task))
    if not plans:
        raise ValueError(f"suite file '{path}': tasks is empty; give at least one task.")
    return Suite(values["name"], tuple(plans), tuple(values["methods"]), tuple(values["seeds"]))


_PLAN_FIELDS = dataclasses.fields(TaskPlan)
_TYPES = {"str": str, "int": int, "list": list}


def _check_fields(path: Path, where: str, values: Any, types: dict[str, Any]) -> None:
    """Raises ValueError unless ``values`` is an object with exactly the fields ``types``
    names, each of its type (``bool`` is no ``int``)."""
    if not isinstance(values, dict):
        raise ValueError(f"suite file '{path}': {where} must be a JSON object.")
    missing, unknown = sorted(set(types) - set(values)), sorted(set(values) - set(types))
    if missing or unknown:
        raise ValueError(
            f"suite file '{path}': {where} has missing field(s) {missing} and unknown field(s) "
            f"{unknown}; its fields are {sorted(types)}."
        )
    for name, wanted in types.items():
        kind = _TYPES.get(wanted, wanted) if isinstance(wanted, str) else wanted
        if type(values[name]) is not kind:
            raise ValueError(
                f"suite file '{path}': {where}.{name} must be {kind.__name__}, got "
                f"{values[name]!r}."
            )
