"""Robustness curves: a policy's return against the severity of each shift, and one robustness
number per shift with its interval.

For each severity ``s`` of a grid and each shift, the policy plays the episodes of
:func:`mcgd_envs.evaluation.evaluate_under_shifts` with the shift's ``severity`` option at ``s``
(``docs/shifts.md``); severity 0 is the standard world, played once for every shift. Per seed,
the curve is normalised by the standard world, ``n(s) = (R(s) - random) / (R(0) - random)``
(``R(s) / R(0)`` without reference returns), and its **robustness** is the area under ``n``
over the grid divided by the grid's width (a point grid: ``n`` there), in percent: 100 for a
policy whose return does not depend on the severity, 0 for one that falls to the random level
at once. Over seeds it is summarised as every score of the harness is: mean, std, IQM and its
95 % interval; :func:`robustness_improvement` gives the probability that one policy is more
robust than another.

>>> from mcgd_envs.policies import EnvInfo, RandomPolicy
>>> policy = RandomPolicy(EnvInfo.of("mcgd/Spread-v0"))
>>> curves = evaluate_severities("mcgd/Spread-v0", policy, [0, 1], episodes=2, seeds=[0, 1])
>>> curves["severities"], sorted(curves["curves"])
([0.0, 1.0], ['attribute', 'dropout'])
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from mcgd_envs.evaluation import METADATA, evaluate_under_shifts, summarize
from mcgd_envs.intervals import probability_of_improvement_interval

SHIFTED = ("attribute", "dropout")
"""The shifts a robustness curve grades."""


def evaluate_severities(
    env_id: str,
    policy: Any,
    severities: Sequence[float],
    shifts: Sequence[str] = SHIFTED,
    episodes: int = 100,
    seeds: Sequence[int] = (0, 1, 2, 3, 4),
    reference_returns: tuple[float, float] | None = None,
    policy_name: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = False,
    shift_options: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, Any]:
    """Scores ``policy`` along every shift's severity grid.

    Args:
        env_id, policy, episodes, seeds: as :func:`mcgd_envs.evaluation.evaluate_under_shifts`.
        reference_returns, policy_name, env_kwargs, progress: as there too.
        severities: the grid, each ``>= 0``, increasing; 0 is added where missing (the
            normalised curve starts from the standard world).
        shifts: any of :data:`SHIFTED`.
        shift_options: per shift, options besides the severity (e.g. the dropout's unit).

    Returns:
        ``{"severities": [s ...], "curves": {shift: [summary per severity]},
        "robustness": {shift: summary of the per-seed robustness in percent},
        "metadata": ...}``; a summary is :func:`mcgd_envs.evaluation.summarize`'s (with
        ``"normalized"`` where reference returns are given). Plain values, ready for JSON.

    Raises:
        ValueError: an empty, negative, unordered or repeated grid, a shift that is not one of
            :data:`SHIFTED`, a severity a shift refuses (named by the shift), or whatever
            :func:`~mcgd_envs.evaluation.evaluate_under_shifts` refuses.
    """
    grid = severity_grid(severities)
    unknown = [shift for shift in shifts if shift not in SHIFTED]
    if unknown or not shifts:
        raise ValueError(f"robustness curves grade the shifts {list(SHIFTED)}; got {list(shifts)}.")
    options = {shift: dict((shift_options or {}).get(shift, {})) for shift in shifts}
    common = dict(
        episodes=episodes,
        seeds=seeds,
        reference_returns=reference_returns,
        policy_name=policy_name,
        env_kwargs=env_kwargs,
        progress=progress,
    )
    for shift in shifts:  # every severity is checked before any episode is played
        for severity in grid[1:]:
            _check_severity(env_id, shift, {**options[shift], "severity": severity})
    standard = evaluate_under_shifts(env_id, policy, shifts=["none"], **common)
    curves = {shift: [standard["none"]] for shift in shifts}
    for shift in shifts:
        for severity in grid[1:]:
            graded = {shift: {**options[shift], "severity": severity}}
            scored = evaluate_under_shifts(
                env_id, policy, shifts=[shift], shift_options=graded, **common
            )
            curves[shift].append(scored[shift])
    metadata = dict(standard[METADATA])
    metadata.update(shifts=list(shifts), severities=grid, shift_options=options)
    return {
        "severities": grid,
        "curves": curves,
        "robustness": {
            shift: summarize(robustness_scores(grid, curve, reference_returns))
            for shift, curve in curves.items()
        },
        METADATA: metadata,
    }


def robustness_scores(
    severities: Sequence[float],
    curve: Sequence[Mapping[str, Any]],
    reference_returns: tuple[float, float] | None = None,
) -> list[float]:
    """Each seed's robustness in percent (module docstring) from its returns along ``curve``.

    Args:
        severities: the grid ``(S,)``, starting at 0.
        curve: one summary per severity, each with ``per_seed`` returns ``(seeds,)``.
        reference_returns: ``(random, expert)``; ``None`` normalises by ``R(0)`` alone.

    Raises:
        ValueError: a seed's standard-world return equals the random level (or 0 without
            reference returns), so nothing can be normalised by it.
    """
    returns = np.array([entry["per_seed"] for entry in curve], dtype=np.float64)  # (S, seeds)
    floor = 0.0 if reference_returns is None else float(reference_returns[0])
    span = returns[0] - floor
    if np.any(span == 0):
        raise ValueError(
            "a seed's standard-world return equals the random level, so its curve cannot be "
            "normalised; score it with more episodes or other seeds."
        )
    normalized = (returns - floor) / span  # (S, seeds)
    grid = np.asarray(severities, dtype=np.float64)
    if len(grid) == 1:
        return (100.0 * normalized[0]).tolist()
    widths = np.diff(grid)[:, None]
    area = ((normalized[1:] + normalized[:-1]) / 2 * widths).sum(axis=0)
    return (100.0 * area / (grid[-1] - grid[0])).tolist()


def robustness_improvement(
    first: Mapping[str, Any], second: Mapping[str, Any], shift: str
) -> tuple[float, tuple[float, float]]:
    """``P(first more robust than second)`` under ``shift`` and its 95 % interval, over their
    seeds' robustness scores (:func:`mcgd_envs.intervals.probability_of_improvement_interval`)."""
    x = np.asarray(first["robustness"][shift]["per_seed"], dtype=np.float64)
    y = np.asarray(second["robustness"][shift]["per_seed"], dtype=np.float64)
    return probability_of_improvement_interval([x], [y])


def format_robustness(results_by_policy: Mapping[str, Mapping[str, Any]]) -> str:
    """A Markdown report: per shift, each policy's IQM return at every severity and its
    robustness (IQM [95 % interval]); with several policies, the probability of improvement
    of each over each other."""
    first = next(iter(results_by_policy.values()))
    grid, shifts = first["severities"], list(first["curves"])
    lines = [f"# {first[METADATA]['env_id']}: robustness curves", ""]
    for shift in shifts:
        header = " | ".join(f"s = {severity:g}" for severity in grid)
        lines += [f"## {shift}", "", f"| policy | {header} | robustness (%) |"]
        lines.append("|---|" + "---:|" * (len(grid) + 1))
        for name, results in results_by_policy.items():
            points = " | ".join(f"{entry['iqm']:.1f}" for entry in results["curves"][shift])
            score = results["robustness"][shift]
            low, high = score["ci95"]
            lines.append(f"| {name} | {points} | {score['iqm']:.1f} [{low:.1f}, {high:.1f}] |")
        lines.append("")
        names = list(results_by_policy)
        for index, a in enumerate(names):
            for b in names[index + 1 :]:
                value, (low, high) = robustness_improvement(
                    results_by_policy[a], results_by_policy[b], shift
                )
                interval = f"{value:.2f} [{low:.2f}, {high:.2f}]"
                lines.append(f"- P({a} more robust than {b}) = {interval}")
        if len(names) > 1:
            lines.append("")
    metadata = first[METADATA]
    seeds = ", ".join(str(seed) for seed in metadata["seeds"])
    lines.append(
        f"Team return at every severity: the IQM over seeds {seeds} of the mean over "
        f"{metadata['episodes']} episodes each; robustness: the area under the return "
        "normalised by the standard world's, 100 (R(s) - random) / (R(0) - random), over the "
        "severities scored, per seed, then the seeds' IQM and its 95 % bootstrap interval."
    )
    return "\n".join(lines) + "\n"


def severity_grid(severities: Sequence[float]) -> list[float]:
    """The grid a curve is scored along: ``severities`` as floats, with the standard world's 0
    first where it is missing.

    Raises:
        ValueError: a value that is not a finite number >= 0, or a grid that does not increase.
    """
    try:
        grid = [float(severity) for severity in severities]
    except (TypeError, ValueError):
        raise ValueError(f"severities must be numbers, got {list(severities)!r}.") from None
    if not grid or not np.all(np.isfinite(grid)) or min(grid) < 0:
        raise ValueError(f"severities must be finite numbers >= 0, got {grid}.")
    if grid[0] != 0.0:
        grid = [0.0, *grid]
    if any(later <= earlier for earlier, later in zip(grid, grid[1:])):
        raise ValueError(f"severities must increase without repeats, got {grid}.")
    return grid


def _check_severity(env_id: str, shift: str, options: Mapping[str, Any]) -> None:
    """Builds one world of ``shift`` at these options and resets it, which refuses a severity
    the shift cannot carry (naming the shift)."""
    from mcgd_envs.registry import vector_env

    try:
        env = vector_env(env_id, 1, seed=0, shift=shift, shift_options=dict(options))
        env.reset(seed=0)
        env.close()
    except ValueError as error:
        raise ValueError(
            f"the {shift} shift at severity {options['severity']:g}: {error}"
        ) from None


def plot_robustness(results_by_policy: Mapping[str, Mapping[str, Any]], path: Any) -> None:
    """Draws one panel per shift into the picture ``path``: each policy's IQM return against
    the severity, with its 95 % interval as a band and its robustness in the legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = next(iter(results_by_policy.values()))
    shifts = list(first["curves"])
    figure, panels = plt.subplots(1, len(shifts), figsize=(5.2 * len(shifts), 3.8), dpi=110)
    for axes, shift in zip(np.atleast_1d(panels), shifts):
        for index, (name, results) in enumerate(results_by_policy.items()):
            grid, curve = results["severities"], results["curves"][shift]
            low, high = np.array([entry["ci95"] for entry in curve]).T
            color = f"C{index % 10}"
            label = f"{name} ({results['robustness'][shift]['iqm']:.0f} %)"
            axes.plot(grid, [entry["iqm"] for entry in curve], "o-", color=color, label=label)
            axes.fill_between(grid, low, high, color=color, alpha=0.15, linewidth=0)
        axes.set_title(f"{first[METADATA]['env_id']}: {shift}")
        axes.set_xlabel("severity (0: standard world, 1: the shifted world)")
        axes.set_ylabel("team return (IQM over seeds)")
        axes.grid(alpha=0.3)
        axes.legend(fontsize="small")
    figure.tight_layout()
    figure.savefig(path, format="png")
    plt.close(figure)


def read_robustness(paths: Sequence[Any]) -> dict[str, dict[str, Any]]:
    """``{policy name: results}`` of the JSON files of ``mcgd eval --severity --json``, in order
    (a name repeated gets its file's name beside it).

    Raises:
        ValueError: a file that is not such results, or files of other tasks, grids or shifts
            (one line naming the file and what differs).
    """
    import json
    from pathlib import Path

    by_policy: dict[str, dict[str, Any]] = {}
    first = None
    for path in paths:
        try:
            results = json.loads(Path(path).read_text())
        except json.JSONDecodeError as error:
            raise ValueError(f"'{path}' is not JSON ({error}).") from None
        if not isinstance(results, dict) or not {"curves", "severities", METADATA} <= set(results):
            raise ValueError(
                f"'{path}' holds no robustness curves; write them with 'mcgd eval --severity "
                "LIST --json FILE'."
            )
        key = (results[METADATA]["env_id"], results["severities"], sorted(results["curves"]))
        if first is not None and key != first:
            raise ValueError(
                f"'{path}' scores {key[0]} along {key[1]} under {key[2]}, but the first file "
                f"scores {first[0]} along {first[1]} under {first[2]}; compare curves of one "
                "task, grid and set of shifts."
            )
        first = key
        name = str(results[METADATA]["policy"])
        by_policy[name if name not in by_policy else f"{name} ({Path(path).name})"] = results
    return by_policy
