"""``mcgd reproduce``'s results across seeds, and their Markdown report (``docs/results.md``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from mcgd_agent.experiments.suites import SHORT_RUN_CONFIGS
from mcgd_envs.evaluation import SHIFTS, summarize
from mcgd_envs.package_version import PACKAGE


def combine_seeds(evaluations: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """One summary per shift over training seeds, from each seed's one-seed evaluation.

    Args:
        evaluations: :func:`evaluate_under_shifts` results, each for one seed.

    Returns:
        ``{shift: {"mean", "std", "per_seed"}}`` (``"normalized"`` too where the evaluations
        have it).
    """
    combined = {}
    for shift in SHIFTS:
        summary = summarize([value for entry in evaluations for value in entry[shift]["per_seed"]])
        if "normalized" in evaluations[0][shift]:
            summary["normalized"] = summarize(
                [value for entry in evaluations for value in entry[shift]["normalized"]["per_seed"]]
            )
        combined[shift] = summary
    return combined


def format_report(results: Mapping[str, Any], command: str) -> str:
    """The Markdown report of :func:`run_suite`'s ``results``, made by ``command``."""
    lines = [
        "# Results",
        "",
        f"Made by `{command}` with {PACKAGE} {results['package_version']} on {results['date']}, "
        f"{results['cpu_count']} CPU cores, in {results['seconds'] / 60:.0f} minutes. Each cell is "
        f"the mean ± std over training seeds {results['seeds']} of the mean team return of the "
        "evaluation episodes (evaluation seed = training seed); the normalised score "
        "`100 * (return - random) / (behaviour - random)`, where the task's reference returns are "
        "known, follows in brackets.",
        "",
        "Every method runs with its default config (`mcgd train --help`), except "
        + "; ".join(
            f"{method}: " + ", ".join(f"`{name}` {value}" for name, value in fields.items())
            for method, fields in SHORT_RUN_CONFIGS.items()
        )
        + " (runs this short need larger learning rates than the paper's 2e-4).",
        "",
    ]
    for env_id, task in results["tasks"].items():
        plan = task["plan"]
        lines += [
            f"## {env_id}",
            "",
            f"Dataset: {plan['dataset_episodes']} episodes of the `{plan['quality']}` behaviour "
            f"level (`{Path(task['dataset']).name}`); {plan['train_steps']} training steps per "
            f"method; {plan['eval_episodes']} evaluation episodes per seed and shift.",
            "",
            "| method | " + " | ".join(SHIFTS) + " |",
            "|---|" + "---:|" * len(SHIFTS),
        ]
        for method, by_shift in task["methods"].items():
            cells = [_cell(by_shift[shift]) for shift in SHIFTS]
            lines.append(f"| {method} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Where MCGD does and does not beat the baselines", ""]
    lines += comparison_lines(results)
    return "\n".join(lines) + "\n"


def comparison_lines(results: Mapping[str, Any]) -> list[str]:
    """One line per task and shift comparing MCGD with the best baseline and with Diffusion-QL
    (the diffusion policy without a coordination graph), then a count of the wins."""
    lines, wins, cells = [], 0, 0
    for env_id, task in results["tasks"].items():
        methods = task["methods"]
        if "mcgd" not in methods or len(methods) < 2:
            continue
        for shift in SHIFTS:
            ours = methods["mcgd"][shift]["mean"]
            baselines = {name: m[shift]["mean"] for name, m in methods.items() if name != "mcgd"}
            best = max(baselines, key=baselines.get)
            verdict = "beats" if ours > baselines[best] else "does not beat"
            wins += ours > baselines[best]
            cells += 1
            line = (
                f"- {env_id}, {shift}: MCGD {ours:.1f} {verdict} the best baseline, {best} "
                f"{baselines[best]:.1f} ({_relative(ours, baselines[best])})"
            )
            if "diffusion-ql" in baselines and best != "diffusion-ql":
                line += (
                    f"; Diffusion-QL {baselines['diffusion-ql']:.1f} "
                    f"({_relative(ours, baselines['diffusion-ql'])})"
                )
            lines.append(line + ".")
    if cells:
        lines += [
            "",
            f"MCGD is ahead of every baseline in {wins} of {cells} task-shift cells. The paper "
            "reports +5.7 % over the best diffusion baseline on standard MPE data and up to "
            "+14.2 % under agent dropout, from far longer training than these runs; a difference "
            "smaller than the standard deviations above is not a result either way.",
        ]
    return lines


def _relative(ours: float, theirs: float) -> str:
    """``ours`` relative to ``theirs``: ``"+3.2 %"``."""
    if theirs == 0:
        return f"{ours - theirs:+.1f}"
    return f"{100 * (ours - theirs) / abs(theirs):+.1f} %"


def _cell(summary: Mapping[str, Any]) -> str:
    cell = f"{summary['mean']:.1f} ± {summary['std']:.1f}"
    if "normalized" in summary:
        cell += f" [{summary['normalized']['mean']:.0f}]"
    return cell
