"""What ``mcgd reproduce`` runs: suites of tasks, methods and seeds, and the config changes of
short runs."""

from __future__ import annotations

from dataclasses import dataclass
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
        name: ``"quick"`` or ``"full"``.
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
"""The quick suite finishes within an hour on 2 cores; the full one covers the six tasks."""

SHORT_RUN_CONFIGS: dict[str, dict[str, Any]] = {
    "mcgd": {"denoiser_lr": 1e-3, "critic_lr": 1e-3},
}
"""Config fields changed from the defaults for runs of thousands rather than 10^5 steps (the
paper's 2e-4 learning rate needs far more steps than a suite can afford on a CPU)."""
