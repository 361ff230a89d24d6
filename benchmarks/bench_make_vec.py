"""``gymnasium.make_vec`` with the vector entry point against ``vectorization_mode="sync"``.

For Spread and HalfCheetah 2x3 at B = 8 and 64 worlds: env-steps (worlds x steps) per second of
``make_vec(id, B, "vector_entry_point")`` (the batched engine behind the joint view's spaces)
against ``make_vec(id, B, "sync")`` (Gymnasium's ``SyncVectorEnv`` of B ``gymnasium.make(id)``
envs), and against the engine itself (``mcgd_envs.vector_env``), whose row shows what
Gymnasium's layout of observations and infos costs. Random actions are drawn beforehand, so the
timing covers the environments only; autoresets are included. Every number is the median of
``--repeats`` timed runs; the three runs of a row take turns, so a slow spell of the machine
slows them alike.

Run from the repository root: ``python -m benchmarks.bench_make_vec`` (``--smoke``: one short
run of every number, to check that the script works).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import gymnasium
import numpy as np

import mcgd_envs
from benchmarks.envs_mpe import HEADER, vector_run
from benchmarks.timing import SMOKE_HELP, SMOKE_SCALE, interleaved_median_rates, print_table

TASKS = (
    ("Spread", "mcgd/Spread-v0", 6_400),
    ("HalfCheetah 2x3", "mcgd/HalfCheetah-2x3-v0", 3_200),
)
"""(label, id, env-steps per timed run)."""
BATCH_SIZES = (8, 64)


def make_vec_run(envs: gymnasium.vector.VectorEnv, actions: np.ndarray) -> Callable[[], int]:
    """A timed run stepping ``envs`` with ``actions[t]`` (``(B, N * act_dim)``) from a seeded
    reset."""

    def run() -> int:
        envs.reset(seed=0)
        for action in actions:
            envs.step(action)
        return actions.shape[0] * actions.shape[1]

    return run


def rows(repeats: int = 3, scale: float = 1.0) -> list[tuple]:
    """``(name, our env-steps/s, peer name, peer env-steps/s, ratio)``, two rows per task and
    batch size; ``scale`` shortens every timed run (``--smoke`` runs 0.02)."""
    rng = np.random.default_rng(0)
    table = []
    for label, env_id, env_steps in TASKS:
        for size in BATCH_SIZES:
            ours = gymnasium.make_vec(env_id, size, "vector_entry_point")
            sync = gymnasium.make_vec(env_id, size, "sync")
            engine = mcgd_envs.vector_env(env_id, size, seed=0)
            steps = max(int(env_steps * scale) // size, 2)
            actions = rng.uniform(-1, 1, (steps, *ours.action_space.shape)).astype(np.float32)
            engine_actions = actions.reshape(steps, size, len(engine.possible_agents), -1)
            rates = interleaved_median_rates(
                {
                    "ours": make_vec_run(ours, actions),
                    "sync": make_vec_run(sync, actions),
                    "engine": vector_run(engine, engine_actions),
                },
                repeats,
            )
            name = f"{label} make_vec B={size}"
            for peer, peer_name in (("sync", "make_vec sync"), ("engine", "vector_env")):
                table.append(
                    (name, rates["ours"], peer_name, rates[peer], rates["ours"] / rates[peer])
                )
            for envs in (ours, sync, engine):
                envs.close()
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per number")
    parser.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = parser.parse_args()
    repeats, scale = (1, SMOKE_SCALE) if args.smoke else (args.repeats, 1.0)
    print_table(HEADER, rows(repeats, scale))


if __name__ == "__main__":
    main()
