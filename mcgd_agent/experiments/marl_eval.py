"""A suite's scores in MARL-eval's JSON layout (Gorsane et al. 2022, ``instadeepai/marl-eval``),
the offline-MARL community's evaluation format, which its tools and rliable read.

``{"mcgd": {task: {method: {"run_<seed>": {"step_0": {"step_count": steps, "return":
[episode returns]}, "absolute_metrics": {"return": [episode returns]}}}}}}``: one task per
suite task and shift (``spread``, ``spread_attribute``, ``spread_dropout``), one run per
training seed, its evaluation episodes' team returns at the end of training. Runs evaluated
before per-episode returns were recorded are left out.

>>> layout = marl_eval_layout({"tasks": {}})
>>> layout
{'mcgd': {}}
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

ENVIRONMENT = "mcgd"
"""MARL-eval's environment name for every task of the suite."""
METRIC = "return"
"""MARL-eval's metric name: the team return of an evaluation episode."""


def marl_eval_layout(results: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """:func:`~mcgd_agent.experiments.reproduce.run_suite`'s ``results`` in MARL-eval's layout
    (module docstring)."""
    tasks: dict[str, Any] = {}
    for task in results["tasks"].values():
        plan = task["plan"]
        slug = plan["env_id"].split("/")[-1].removesuffix("-v0").lower()
        for method, shifts in task["methods"].items():
            for shift, summary in shifts.items():
                if "per_episode" not in summary:
                    continue
                name = slug if shift == "none" else f"{slug}_{shift}"
                runs = tasks.setdefault(name, {}).setdefault(method, {})
                for seed, returns in zip(summary["seeds"], summary["per_episode"]):
                    runs[f"run_{seed}"] = {
                        "step_0": {"step_count": plan["train_steps"], METRIC: list(returns)},
                        "absolute_metrics": {METRIC: list(returns)},
                    }
    return {ENVIRONMENT: tasks}
