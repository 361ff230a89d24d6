"""Today's training step of every algorithm beside an earlier revision's, timed in one run.

Each measurement is a fresh process of :mod:`benchmarks.training_step` started in a folder
that holds one version of the packages (the repository itself, or the baseline revision's
``mcgd_envs``, ``data_tools`` and ``mcgd_agent`` extracted with ``git archive``), so the two
versions never share an interpreter. The versions take turns, round after round, and every
figure is the median over the rounds.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from benchmarks.timing import print_table

BASELINE_REVISION = "afde0ca"
"""The last revision before the lean training step (fused optimisers, no host reads)."""
ALGORITHMS = ("bc", "matd3bc", "omar", "diffusion-ql", "mcgd")
PACKAGES = ("mcgd_envs", "data_tools", "mcgd_agent")
REPOSITORY = Path(__file__).resolve().parents[1]
SLOW_ALGORITHMS = {"diffusion-ql": 0.5, "mcgd": 0.5}
"""Algorithms whose timed runs hold this fraction of ``steps`` (at least 1): they are slower."""


def extract_revision(revision: str, folder: Path) -> Path:
    """The packages of ``revision`` of this repository, written into ``folder``.

    Raises:
        RuntimeError: git cannot produce them (no repository here, or no such revision).
    """
    command = ["git", "-C", str(REPOSITORY), "archive", revision, *PACKAGES]
    archive = subprocess.run(command, capture_output=True)
    if archive.returncode != 0:
        message = archive.stderr.decode().strip()
        raise RuntimeError(f"git cannot extract revision {revision!r}: {message}")
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    return folder


def worker_command(algo: str, steps: int, repeats: int, *options: str) -> list[str]:
    """The command of one :mod:`benchmarks.training_step` process timing ``algo``, its runs
    holding ``steps`` updates (a share of them for :data:`SLOW_ALGORITHMS`)."""
    algo_steps = max(1, round(steps * SLOW_ALGORITHMS.get(algo, 1.0)))
    command = [sys.executable, "-m", "benchmarks.training_step", "--algo", algo]
    return command + ["--steps", str(algo_steps), "--repeats", str(repeats), *options]


def measure_in(tree: Path, algo: str, steps: int, repeats: int, *options: str) -> dict:
    """:func:`benchmarks.training_step.measure` of ``algo`` in a process importing the
    packages of ``tree`` (``options``: more of its command-line options).

    Raises:
        RuntimeError: the process failed, or imported the packages from elsewhere.
    """
    environment = dict(os.environ, PYTHONPATH=str(REPOSITORY))
    command = worker_command(algo, steps, repeats, *options)
    done = subprocess.run(command, cwd=tree, env=environment, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"timing {algo} in '{tree}' failed:\n{done.stderr[-2000:]}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if not Path(result["package"]).is_relative_to(tree):
        raise RuntimeError(f"timing {algo} in '{tree}' imported '{result['package']}'")
    return result


def stacking_gains(
    seeds: int, steps: int, repeats: int, rounds: int, algorithms=ALGORITHMS, device: str = "cpu"
) -> dict[str, tuple[float, float]]:
    """:func:`benchmarks.training_step.stacking_gains` of every algorithm today on ``device``
    (medians over ``rounds`` processes), printed as a table."""
    gains = {}
    for algo in algorithms:
        options = ("--stacking-gains", str(seeds), "--device", device)
        command = worker_command(algo, steps, repeats, *options)
        values = []
        for _ in range(rounds):
            done = subprocess.run(
                command, cwd=REPOSITORY, capture_output=True, text=True, check=True
            )
            values.append([float(v) for v in done.stdout.strip().splitlines()[-1].split()])
        gains[algo] = tuple(statistics.median(column) for column in zip(*values, strict=True))
    print(f"\n{seeds} seeds as one stack (256 transitions each) on {device}, gain per seed:\n")
    rows = [[a, f"{stack:.2f}x", f"{ceiling:.2f}x"] for a, (stack, ceiling) in gains.items()]
    print_table(["algorithm", "stack", f"ceiling (one update on {seeds} x 256)"], rows)
    return gains


def median_result(results: Sequence[dict]) -> dict:
    """The median of every number over ``results`` (the last one's operation shares)."""
    numbers = ("updates_per_second", "gflops_per_second", "matrix_product_gflops_per_second")
    merged = dict(results[-1])
    for name in (*numbers, "operations", "matrix_product_time_share"):
        merged[name] = statistics.median(result[name] for result in results)
    return merged


def compare_training_steps(
    baseline: str | None, steps: int, repeats: int, rounds: int, algorithms=ALGORITHMS
) -> dict[str, dict[str, dict]]:
    """Times every algorithm today and at ``baseline`` (``None``: today only), prints the
    tables and returns ``{algorithm: {"today": ..., "baseline": ...}}``. Beside a baseline,
    today's step runs at the baseline's config (``--earlier-defaults``): the same algorithm
    and networks, so the ratio is the step's alone."""
    with tempfile.TemporaryDirectory() as folder:
        trees = {"today": REPOSITORY}
        options = {"today": ("--earlier-defaults",) if baseline else (), "baseline": ()}
        if baseline is not None:
            trees["baseline"] = extract_revision(baseline, Path(folder))
        results: dict[str, dict[str, list[dict]]] = {}
        for algo in algorithms:
            runs: dict[str, list[dict]] = {version: [] for version in trees}
            names = list(trees)
            for round_index in range(rounds):
                first = round_index % len(names)
                for version in names[first:] + names[:first]:
                    figures = measure_in(trees[version], algo, steps, repeats, *options[version])
                    runs[version].append(figures)
            results[algo] = runs
            print(f"timed {algo}", file=sys.stderr, flush=True)
    medians = {
        algo: {version: median_result(runs) for version, runs in by_version.items()}
        for algo, by_version in results.items()
    }
    print_comparison(medians, baseline)
    return medians


def print_comparison(medians: dict[str, dict[str, dict]], baseline: str | None) -> None:
    """The step table (and, with a baseline, its ratios) and the most frequent operations."""
    header = ["algorithm", "updates/s", "GFLOP/update", "GFLOP/s", "of matmul peak"]
    header += ["matmul time", "ops/update", "host reads"]
    if baseline is not None:
        header += [f"updates/s at {baseline}", "speed-up", f"ops at {baseline}", "ops ratio"]
        header += [f"host reads at {baseline}"]
    rows = []
    for algo, versions in medians.items():
        today = versions["today"]
        row: list[object] = [
            algo,
            today["updates_per_second"],
            today["flops_per_update"] / 1e9,
            today["gflops_per_second"],
            f"{today['gflops_per_second'] / today['matrix_product_gflops_per_second']:.0%}",
            f"{today['matrix_product_time_share']:.0%}",
            round(today["operations"]),
            today["host_reads_per_update"],
        ]
        if baseline is not None:
            before = versions["baseline"]
            row += [
                before["updates_per_second"],
                f"{today['updates_per_second'] / before['updates_per_second']:.2f}x",
                round(before["operations"]),
                f"1/{before['operations'] / today['operations']:.1f}",
                before["host_reads_per_update"],
            ]
        rows.append(row)
    peak = statistics.median(
        v["today"]["matrix_product_gflops_per_second"] for v in medians.values()
    )
    print(f"training step, one thread; a 1024^2 matrix product runs at {peak:.0f} GFLOP/s\n")
    print_table(header, rows)
    print()
    top = [
        [algo, ", ".join(f"{name} {share:.0%}" for name, share in v["today"]["top_operations"])]
        for algo, v in medians.items()
    ]
    print_table(["algorithm", "most frequent operations today (share of ops/update)"], top)
