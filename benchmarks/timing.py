"""Shared timing for the benchmark scripts: medians of repeated runs, and a printed table."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Hashable, Mapping, Sequence

SMOKE_SCALE = 0.02
"""How much of every timed run a ``--smoke`` run of a benchmark script does (once each)."""
SMOKE_HELP = "one short run of every number: checks that the script works, times nothing"


def median_rate(run: Callable[[], int], repeats: int = 3) -> float:
    """Median over ``repeats`` calls of ``run`` of (items it reports) / (seconds it took).

    ``run`` does the timed work and returns how many items (steps, transitions) it processed.
    """
    return interleaved_median_rates({"run": run}, repeats)["run"]


def interleaved_median_rates(
    runs: Mapping[Hashable, Callable[[], int]], repeats: int = 3
) -> dict[Hashable, float]:
    """:func:`median_rate` of every run, the runs taking turns: each round times every run
    once, so a slow spell of a shared machine slows all of them alike and their ratios hold.
    Round ``r`` starts with run ``r`` (mod the number of runs), so no run is always the one
    that follows the heaviest."""
    rates: dict[Hashable, list[float]] = {name: [] for name in runs}
    names = list(runs)
    for round_index in range(repeats):
        first = round_index % len(names)
        for name in names[first:] + names[:first]:
            run = runs[name]
            start = time.perf_counter()
            items = run()
            rates[name].append(items / (time.perf_counter() - start))
    return {name: statistics.median(values) for name, values in rates.items()}


def print_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
    """Prints ``rows`` under ``header`` as an aligned Markdown table."""
    cells = [list(map(str, header))] + [[_format(value) for value in row] for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(header))]
    for index, row in enumerate(cells):
        print("| " + " | ".join(value.rjust(w) for value, w in zip(row, widths)) + " |")
        if index == 0:
            print("|" + "|".join("-" * (w + 2) for w in widths) + "|")


def _format(value: object) -> str:
    if isinstance(value, float):
        return f"{value:,.2f}" if abs(value) < 100 else f"{value:,.0f}"
    return str(value)
