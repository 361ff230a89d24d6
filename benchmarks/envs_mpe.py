"""Throughput of the MPE tasks against mpe2, in one process, resets included.

Every number is the median of ``repeats`` timed runs of random actions (drawn beforehand, so
the timing covers the environments only). Single envs step through PettingZoo's parallel API;
``vector_env`` rows count env-steps (worlds x steps) per second. The peer is mpe2's newest
``simple_spread`` / ``simple_tag`` (``_v3`` in mpe2 1.1, ``_v4`` in 1.2) parallel env with
``continuous_actions=True`` (its Tag steps the prey as a fourth agent; ours runs the scripted
evader, ``prey_policy="evader"``, inside the step, so that both prey move and are computed
every step).

Run from the repository root: ``python -m benchmarks.envs_mpe``
"""

from __future__ import annotations

import importlib
import pkgutil
import re
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np

from benchmarks.timing import median_rate, print_table
from mcgd_envs.mpe import spread_v0, tag_v0

SINGLE_STEPS = 2500
"""Steps per timed run of a single env: 100 episodes of 25."""
VECTOR_ENV_STEPS = 100_000
"""About this many env-steps per timed run of a vector env (at most ``SINGLE_STEPS`` steps)."""
BATCH_SIZES = (1, 64, 1024)
HEADER = ("benchmark", "ours (steps/s)", "peer", "peer (steps/s)", "ratio")


def parallel_run(env: Any, actions: np.ndarray) -> Callable[[], int]:
    """A timed run stepping ``env`` (PettingZoo parallel API) with ``actions[t, agent]``,
    resetting whenever the episode ends."""
    names = list(env.possible_agents)

    def run() -> int:
        env.reset(seed=0)
        for action in actions:
            env.step(dict(zip(names, action)))
            if not env.agents:
                env.reset()
        return len(actions)

    return run


def vector_run(batch: Any, actions: np.ndarray) -> Callable[[], int]:
    """A timed run stepping a vector env with ``actions[t]`` (``(B, N, 2)``); the env was
    seeded when built, every run resets it by continuing the worlds' generators."""

    def run() -> int:
        batch.reset()
        for action in actions:
            batch.step(action)
        return actions.shape[0] * actions.shape[1]

    return run


def newest_mpe2_module(stem: str) -> ModuleType:
    """mpe2's newest version of the task ``stem`` (e.g. ``"simple_spread"``): mpe2 bumps the
    suffix (``simple_spread_v3`` in 1.1, ``_v4`` in 1.2) and keeps only the newest."""
    import mpe2

    versions = [
        int(match.group(1))
        for module in pkgutil.iter_modules(mpe2.__path__)
        if (match := re.fullmatch(rf"{stem}_v(\d+)", module.name))
    ]
    if not versions:
        raise ImportError(f"mpe2 {mpe2.__version__} has no {stem}_v* module.")
    return importlib.import_module(f"mpe2.{stem}_v{max(versions)}")


def rows(repeats: int = 3, scale: float = 1.0) -> list[tuple]:
    """``(name, our steps/s, peer name, peer steps/s, ratio)`` for Spread and Tag; ``scale``
    shortens every timed run (the smoke test of the script runs 0.02)."""
    single_steps = max(int(SINGLE_STEPS * scale), 25)
    rng = np.random.default_rng(0)
    table = []
    for label, module, peer_module, options in (
        ("Spread", spread_v0, newest_mpe2_module("simple_spread"), {}),
        ("Tag", tag_v0, newest_mpe2_module("simple_tag"), {"prey_policy": "evader"}),
    ):
        peer_env = peer_module.parallel_env(continuous_actions=True)
        peer_actions = rng.uniform(0, 1, (single_steps, len(peer_env.possible_agents), 5))
        peer_name = f"mpe2 {peer_env.metadata['name']}"
        peer = median_rate(parallel_run(peer_env, peer_actions.astype(np.float32)), repeats)

        ours_actions = rng.uniform(-1, 1, (single_steps, 3, 2)).astype(np.float32)
        ours = median_rate(parallel_run(module.parallel_env(**options), ours_actions), repeats)
        table.append((f"{label} parallel_env", ours, peer_name, peer, ours / peer))
        for size in BATCH_SIZES:
            steps = min(single_steps, max(int(VECTOR_ENV_STEPS * scale) // size, 50))
            actions = rng.uniform(-1, 1, (steps, size, 3, 2))
            batch = module.vector_env(size, seed=0, **options)
            rate = median_rate(vector_run(batch, actions), repeats)
            table.append((f"{label} vector_env B={size}", rate, peer_name, peer, rate / peer))
    return table


if __name__ == "__main__":
    print_table(HEADER, rows())
