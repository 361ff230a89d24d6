"""Evaluating a trained policy over seeds: ``episodes`` episodes per seed on a vector env seeded
with that seed; the summary is the mean and standard deviation over seeds of the per-seed mean
team return (the paper's "mean +- std over seeds").
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

import mcgd_envs
from mcgd_agent.algorithms import load_policy
from mcgd_envs.rollout import run_episodes


def evaluate_run(
    directory: str | os.PathLike,
    env_id: str | None = None,
    episodes: int = 10,
    seeds: Sequence[int] = (0,),
) -> dict[str, Any]:
    """Team returns of the policy in ``directory``.

    Args:
        directory: a run directory of ``mcgd train``.
        env_id: the environment; ``None`` means the one the policy was trained for (with the
            dataset's keyword arguments, which are also used when ``env_id`` names it).
        episodes: episodes per seed (one per world of the vector env).
        seeds: seeds of the vector env (world ``b`` gets ``seed + b``) and of the policy.

    Returns:
        ``{"policy", "env", "episodes", "seeds", "mean", "std", "per_seed"}``, where
        ``per_seed`` lists ``{"seed", "mean", "std", "returns"}`` per seed.

    Raises:
        FileNotFoundError, ValueError: no usable policy in ``directory``; an unknown env id;
            an env whose agents or sizes differ from the policy's.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}.")
    if not seeds:
        raise ValueError("give at least one seed.")
    policy = load_policy(directory, seed=seeds[0])
    task = policy.task
    env_id = task.env_id if env_id is None else env_id
    env_kwargs = dict(task.env_kwargs) if env_id == task.env_id else {}
    per_seed = []
    for seed in seeds:
        env = mcgd_envs.vector_env(env_id, episodes, seed=seed, **env_kwargs)
        _check_compatible(env, task, env_id)
        policy.reset(seed=seed)
        returns = run_episodes(env, policy.act, seed=seed).returns
        per_seed.append(
            {
                "seed": int(seed),
                "mean": float(returns.mean()),
                "std": float(returns.std()),
                "returns": returns.tolist(),
            }
        )
    means = np.array([entry["mean"] for entry in per_seed])
    return {
        "policy": os.fspath(directory),
        "env": env_id,
        "episodes": int(episodes),
        "seeds": [int(seed) for seed in seeds],
        "mean": float(means.mean()),
        "std": float(means.std()),
        "per_seed": per_seed,
    }


def _check_compatible(env: Any, task: Any, env_id: str) -> None:
    found = (len(env.possible_agents), env.obs_dim, env.act_dim)
    expected = (task.num_agents, task.obs_dim, task.act_dim)
    if found != expected:
        raise ValueError(
            f"{env_id} has {found[0]} agents with observations of {found[1]} and actions of "
            f"{found[2]}, but the policy was trained on {task.env_id} with {expected[0]}, "
            f"{expected[1]} and {expected[2]}; evaluate it in a matching environment."
        )
