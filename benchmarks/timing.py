"""Shared timing for the benchmark scripts: medians of repeated runs, and a printed table."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence


def median_rate(run: Callable[[], int], repeats: int = 3) -> float:
    """Median over ``repeats`` calls of ``run`` of (items it reports) / (seconds it took).

    ``run`` does the timed work and returns how many items (steps, transitions) it processed.
    """
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        items = run()
        rates.append(items / (time.perf_counter() - start))
    return statistics.median(rates)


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
