"""Wall time of one small ``mcgd reproduce`` suite with 1 worker (in this process, no Ray) and
with 2 Ray workers, in the same run, and their ratio (target on 2 cores: >= 1.7x).

The suite: 200 episodes of Spread expert data, the five methods, 2 seeds, ``--steps`` training
steps, 20 evaluation episodes per seed and shift; every run
starts from an empty ``--out``, so both time the datasets, the training runs and the
evaluations. Medians of ``--repeats`` runs each, the two taking turns.

Run from the repository root: ``python -m benchmarks.bench_reproduce [--steps 1500]``
(``--smoke``: a tiny suite once, to check that the script works).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from benchmarks.timing import SMOKE_HELP, interleaved_median_rates, print_table
from mcgd_agent.experiments.reproduce import run_suite
from mcgd_agent.experiments.suites import METHODS, Suite, TaskPlan


def small_suite(steps: int, episodes: int, methods: tuple[str, ...], evaluation: int) -> Suite:
    """Spread expert data of ``episodes`` episodes, ``methods`` with seeds 0 and 1, ``steps``
    training steps per run and ``evaluation`` episodes per seed and shift."""
    plan = TaskPlan("mcgd/Spread-v0", "expert", episodes, steps, evaluation)
    return Suite("bench", (plan,), methods, (0, 1))


def timed_run(suite: Suite, workers: int):
    """A run of ``suite`` with ``workers`` into a fresh folder; reports 1 item (the suite)."""

    def run() -> int:
        with tempfile.TemporaryDirectory() as folder:
            results = run_suite(suite, Path(folder), progress=False, workers=workers)
        if results["errors"]:
            raise RuntimeError(f"the suite failed: {results['errors']}")
        return 1

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500, help="training steps per run")
    parser.add_argument("--repeats", type=int, default=1, help="timed runs per number")
    parser.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = parser.parse_args()
    if args.smoke:
        suite, repeats = small_suite(5, 8, ("bc",), 2), 1
    else:
        suite, repeats = small_suite(args.steps, 200, METHODS, 20), args.repeats
    rates = interleaved_median_rates(
        {workers: timed_run(suite, workers) for workers in (1, 2)}, repeats
    )
    seconds = {workers: 1 / rate for workers, rate in rates.items()}
    (plan,) = suite.tasks
    runs = len(suite.methods) * len(suite.seeds)
    print(f"suite: {runs} runs of {plan.train_steps} steps on {plan.dataset_episodes} episodes\n")
    print_table(
        ("workers", "seconds", "speed-up over 1 worker"),
        [(workers, seconds[workers], seconds[1] / seconds[workers]) for workers in (1, 2)],
    )


if __name__ == "__main__":
    main()
