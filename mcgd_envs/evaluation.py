"""Scoring a policy under shifts: the same policy, the same seeds, in the standard, the
attribute-shifted and the dropout worlds.

For every shift and every seed, ``episodes`` episodes run at once on a ``vector_env`` seeded
with that seed (so the three worlds of a seed start from the same initial states); the score of
a seed is the mean team return of its episodes, and a shift's result is the mean and the
standard deviation of the seeds' scores.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mcgd_envs.registry import vector_env
from mcgd_envs.rollout import ActFunction, run_episodes

SHIFTS = ("none", "attribute", "dropout")


def evaluate_under_shifts(
    env_id: str,
    act: ActFunction,
    shifts: Sequence[str] = SHIFTS,
    episodes: int = 100,
    seeds: Sequence[int] = (0, 1, 2, 3, 4),
) -> dict[str, dict]:
    """Returns ``{shift: {"mean": float, "std": float, "per_seed": [float, ...]}}``.

    Args:
        env_id: a base id such as ``"mcgd/Spread-v0"``.
        act: ``act(observations (B, N, obs_dim), states (B, S)) -> actions (B, N, act_dim)``.
        shifts: any of ``"none"``, ``"attribute"``, ``"dropout"``.
        episodes: episodes per seed, run as that many parallel worlds.
        seeds: one score per seed.
    """
    unknown = [shift for shift in shifts if shift not in SHIFTS]
    if unknown:
        raise ValueError(f"unknown shift(s) {unknown}; choose from {list(SHIFTS)}.")
    results = {}
    for shift in shifts:
        per_seed = []
        for seed in seeds:
            env = vector_env(env_id, episodes, seed=seed, shift=shift)
            per_seed.append(float(run_episodes(env, act, seed=seed).returns.mean()))
        results[shift] = {
            "mean": float(np.mean(per_seed)),
            "std": float(np.std(per_seed)),
            "per_seed": per_seed,
        }
    return results


def format_table(env_id: str, results_by_policy: dict[str, dict[str, dict]]) -> str:
    """A Markdown table, one row per policy and one column per shift, each cell
    ``mean ± std`` of :func:`evaluate_under_shifts`'s results."""
    shifts = list(next(iter(results_by_policy.values())))
    lines = [f"| {env_id} | " + " | ".join(shifts) + " |", "|---|" + "---:|" * len(shifts)]
    for name, results in results_by_policy.items():
        cells = [f"{results[s]['mean']:.1f} ± {results[s]['std']:.1f}" for s in shifts]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
