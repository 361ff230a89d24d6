"""``mcgd reproduce``'s results across seeds and tasks, and their Markdown report
(``docs/results.md``).

A verdict reads from the 95 % intervals of the interquartile means (:mod:`mcgd_envs.intervals`):
MCGD is ahead of (or behind) a baseline only where its interval lies wholly above (below) the
baseline's; overlapping intervals are "no difference shown".
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from mcgd_envs.evaluation import SHIFTS, format_cell, summarize
from mcgd_envs.intervals import iqm_interval, probability_of_improvement_interval
from mcgd_envs.package_version import PACKAGE

AHEAD, BEHIND, NO_DIFFERENCE = "MCGD ahead", "MCGD behind", "no difference shown"
"""The verdicts of :func:`comparison_lines`."""


def combine_seeds(
    evaluations: Sequence[Mapping[str, Any]], seeds: Sequence[int]
) -> dict[str, dict[str, Any]]:
    """One summary per shift over training seeds, from each seed's one-seed evaluation.

    Args:
        evaluations: :func:`evaluate_under_shifts` results, each for one seed, all under the
            same shifts.
        seeds: the training seed of each evaluation.

    Returns:
        ``{shift: summary}`` for the shifts of the evaluations, each the
        :func:`mcgd_envs.evaluation.summarize` of the seeds' scores (``"normalized"`` too
        where the evaluations have it, and ``"per_episode"``, one list of episode returns per
        seed, with those ``"seeds"``, where every evaluation recorded them).
    """
    combined = {}
    for shift in [shift for shift in SHIFTS if shift in evaluations[0]]:
        summary = summarize([value for entry in evaluations for value in entry[shift]["per_seed"]])
        if all("per_episode" in entry[shift] for entry in evaluations):
            summary["per_episode"] = [
                runs for entry in evaluations for runs in entry[shift]["per_episode"]
            ]
            summary["seeds"] = [int(seed) for seed in seeds]
        if "normalized" in evaluations[0][shift]:
            summary["normalized"] = summarize(
                [value for entry in evaluations for value in entry[shift]["normalized"]["per_seed"]]
            )
        combined[shift] = summary
    return combined


def aggregates(results: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Per shift of the suite, the across-task aggregates of :func:`run_suite`'s ``results``.

    Returns:
        ``{shift: {"normalized": {method: {"iqm", "ci95": [low, high], "mean", "tasks"}},
        "probability_of_improvement": {baseline: {"value", "ci95": [low, high], "tasks"}}}}``:
        the IQM of the normalised scores of all seeds of the ``tasks`` tasks with reference
        returns, and the probability that an MCGD seed's team return beats a baseline seed's on
        the same task, averaged over the ``tasks`` tasks that ran both; both with 95 %
        stratified-bootstrap intervals (seeds resampled within each task). Plain floats, ready
        for ``json.dumps``.
    """
    tasks = [task["methods"] for task in results["tasks"].values()]
    methods = list(dict.fromkeys(method for task in tasks for method in task))
    by_shift = {}
    for shift in suite_shifts(results):
        normalized = {method: _normalized_aggregate(tasks, method, shift) for method in methods}
        improvement = {
            baseline: _improvement(tasks, baseline, shift)
            for baseline in methods
            if baseline != "mcgd"
        }
        by_shift[shift] = {
            "normalized": {name: entry for name, entry in normalized.items() if entry},
            "probability_of_improvement": {
                name: entry for name, entry in improvement.items() if entry
            },
        }
    return by_shift


def suite_shifts(results: Mapping[str, Any]) -> tuple[str, ...]:
    """The worlds ``results`` were scored in (all of :data:`SHIFTS` for results older than the
    ``"shifts"`` field)."""
    return tuple(results.get("shifts", SHIFTS))


def _normalized_aggregate(
    tasks: Sequence[Mapping[str, Any]], method: str, shift: str
) -> dict[str, Any] | None:
    """``{"iqm", "ci95", "mean", "tasks"}`` of ``method``'s normalised scores under ``shift``
    over the tasks that have them, or ``None`` where none has."""
    scores = [
        task[method][shift]["normalized"]["per_seed"]
        for task in tasks
        if method in task and "normalized" in task[method][shift]
    ]
    if not scores:
        return None
    iqm, (low, high) = iqm_interval(scores)
    mean = sum(map(sum, scores)) / sum(map(len, scores))
    return {"iqm": iqm, "ci95": [low, high], "mean": mean, "tasks": len(scores)}


def _improvement(
    tasks: Sequence[Mapping[str, Any]], baseline: str, shift: str
) -> dict[str, Any] | None:
    """``{"value", "ci95", "tasks"}``: MCGD's probability of improvement over ``baseline``
    under ``shift``, from the team returns of the tasks that ran both, or ``None`` where none
    did."""
    pairs = [
        (task["mcgd"][shift]["per_seed"], task[baseline][shift]["per_seed"])
        for task in tasks
        if "mcgd" in task and baseline in task
    ]
    if not pairs:
        return None
    ours, theirs = zip(*pairs)
    value, (low, high) = probability_of_improvement_interval(ours, theirs)
    return {"value": value, "ci95": [low, high], "tasks": len(pairs)}


def _training_time(results: Mapping[str, Any]) -> str:
    """`` (this call; the runs trained for ...)``: their training time summed over every call
    of the command that trained them, where the results hold it."""
    train_seconds = results.get("train_seconds", 0.0)
    if not train_seconds:
        return ""
    return (
        f" (this call; the runs trained for {train_seconds / 3600:.1f} CPU-hours in all, "
        "summed over every call that trained them)"
    )


def format_report(results: Mapping[str, Any], command: str) -> str:
    """The Markdown report of :func:`run_suite`'s ``results``, made by ``command``."""
    lines = [
        "# Results",
        "",
        f"Made by `{command}` with {PACKAGE} {results['package_version']} on {results['date']}, "
        f"{results['cpu_count']} CPU cores, {_count(results['workers'], 'worker')}, in "
        f"{results['seconds'] / 60:.0f} minutes{_training_time(results)}. Each cell is "
        f"the mean ± std over training seeds {results['seeds']} of the mean team return of the "
        "evaluation episodes (evaluation seed = training seed + 1,000,000, so no episode starts "
        "where a dataset episode did), then the seeds' interquartile "
        "mean (IQM) with its 95 % stratified-bootstrap interval [low, high]; the normalised "
        "score `100 * (return - random) / (behaviour - random)`, where the task's reference "
        "returns are known, follows as its IQM, `norm.`. With this few seeds the intervals are "
        "wide: they say how little the seeds pin down.",
        "",
        config_line(results),
        "",
    ]
    shifts = suite_shifts(results)
    for env_id, task in results["tasks"].items():
        plan = task["plan"]
        lines += [
            f"## {env_id}",
            "",
            f"Dataset: {plan['dataset_episodes']} episodes of the `{plan['quality']}` behaviour "
            f"level (`{Path(task['dataset']).name}`); {plan['train_steps']} training steps per "
            f"method; {plan['eval_episodes']} evaluation episodes per seed and shift.",
            "",
            *_table(
                "method",
                {m: [_cell(s[shift]) for shift in shifts] for m, s in task["methods"].items()},
                shifts,
            ),
            "",
            *robustness_lines(task, results.get("severities", [])),
        ]
    lines += aggregate_lines(results["aggregates"])
    lines += ["## Where MCGD does and does not beat the baselines", ""]
    lines += comparison_lines(results)
    lines += failure_lines(results.get("errors", []))
    return "\n".join(lines) + "\n"


def config_line(results: Mapping[str, Any]) -> str:
    """The sentence naming each method's algorithm and the config fields it changes."""
    changes = []
    for method, variant in results.get("configs", {}).items():
        fields = ", ".join(f"`{name}` {value}" for name, value in variant["config"].items())
        algo = "" if variant["algo"] == method else variant["algo"]
        if algo or fields:
            changes.append(f"{method}: " + " with ".join(part for part in (algo, fields) if part))
    exceptions = f", except {'; '.join(changes)}" if changes else ""
    return (
        f"Every method runs with its default config (`mcgd train --help`){exceptions}."
        + _family_note(results)
    )


def _family_note(results: Mapping[str, Any]) -> str:
    """`` On the mpe data omar's defaults are ...``: the defaults an algorithm of the suite
    takes on a kind of the suite's data, a family or a family and quality
    (:attr:`mcgd_agent.training.algorithms.Algorithm.data_defaults`), a sentence each."""
    from mcgd_agent.training.algorithms import ALGORITHMS
    from mcgd_envs.registry import spec

    kinds = set()
    for env_id, task in results["tasks"].items():
        family = spec(env_id).family
        kinds |= {family, f"{family}/{task['plan']['quality']}"}
    algos = dict.fromkeys(variant["algo"] for variant in results.get("configs", {}).values())
    notes = []
    for algo in algos:
        entry = ALGORITHMS[algo]
        for kind, defaults in entry.data_defaults.items():
            if kind in kinds:
                fields = ", ".join(f"`{name}` {value}" for name, value in defaults.items())
                notes.append(
                    f" On the {kind} data {algo}'s defaults are {entry.data_defaults_origin}: "
                    f"{fields}."
                )
    return "".join(notes)


def failure_lines(errors: Sequence[Mapping[str, Any]]) -> list[str]:
    """The report's section on the tasks that failed (none: no section); each task's full
    error is in ``<job>.error.log`` under the suite's folder."""
    if not errors:
        return []
    return ["", "## Tasks that failed", "", *(f"- {failure_text(error)}" for error in errors)]


def failure_text(error: Mapping[str, Any]) -> str:
    """``"train mcgd seed 1 on mcgd/Spread-v0: ValueError: ..."``."""
    who = f" {error['method']} seed {error['seed']}" if error["method"] else ""
    return f"{error['job']}{who} on {error['env_id']}: {error['error']}"


def aggregate_lines(by_shift: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The Markdown section of :func:`aggregates`: the normalised IQMs across tasks and the
    probabilities of improvement, each with its interval, one column per shift."""
    lines = ["## Across tasks", ""]
    shifts = tuple(by_shift)
    normalized = _rows(by_shift, "normalized", lambda e: _interval(e["iqm"], e["ci95"], ".1f"))
    if normalized:
        lines += [
            "Normalised score: IQM over every seed of every task with reference returns "
            "[95 % interval].",
            "",
            *_table("method", normalized, shifts),
            "",
        ]
    improvement = _rows(
        by_shift, "probability_of_improvement", lambda e: _interval(e["value"], e["ci95"], ".2f")
    )
    if improvement:
        lines += [
            "Probability of improvement: the chance that an MCGD seed's team return beats a "
            "baseline seed's on the same task, averaged over tasks [95 % interval]; an interval "
            "that holds 0.5 shows no difference.",
            "",
            *_table("MCGD over", improvement, shifts),
            "",
        ]
    return lines


def comparison_lines(results: Mapping[str, Any]) -> list[str]:
    """One line per task and shift comparing MCGD's IQM interval with the best baseline's (the
    highest IQM) and with Diffusion-QL's (the diffusion policy without a coordination graph),
    then a count of the verdicts."""
    lines, verdicts = [], []
    for env_id, task in results["tasks"].items():
        methods = task["methods"]
        if "mcgd" not in methods or len(methods) < 2:
            continue
        for shift in suite_shifts(results):
            ours = methods["mcgd"][shift]
            baselines = {name: m[shift] for name, m in methods.items() if name != "mcgd"}
            best = max(baselines, key=lambda name: baselines[name]["iqm"])
            verdicts.append(_verdict(ours, baselines[best]))
            line = (
                f"- {env_id}, {shift}: MCGD {_summary_interval(ours)} against the best baseline, "
                f"{best} {_summary_interval(baselines[best])} "
                f"({_relative(ours['iqm'], baselines[best]['iqm'])}): {verdicts[-1]}"
            )
            if "diffusion-ql" in baselines and best != "diffusion-ql":
                dql = baselines["diffusion-ql"]
                line += (
                    f"; Diffusion-QL {_summary_interval(dql)} "
                    f"({_relative(ours['iqm'], dql['iqm'])}): {_verdict(ours, dql)}"
                )
            lines.append(line + ".")
    if verdicts:
        lines += [
            "",
            f"MCGD is ahead of the best baseline in {verdicts.count(AHEAD)} of {len(verdicts)} "
            f"task-shift cells and behind it in {verdicts.count(BEHIND)}; the other "
            f"{verdicts.count(NO_DIFFERENCE)} show no difference (the IQM intervals overlap). "
            "The paper reports +5.7 % over the best diffusion baseline on standard MPE data and "
            "up to +14.2 % under agent dropout, from far longer training than these runs.",
        ]
    return lines


def _verdict(ours: Mapping[str, Any], theirs: Mapping[str, Any]) -> str:
    """:data:`AHEAD` or :data:`BEHIND` where the ``ci95`` intervals do not overlap, else
    :data:`NO_DIFFERENCE`."""
    if ours["ci95"][0] > theirs["ci95"][1]:
        return AHEAD
    if ours["ci95"][1] < theirs["ci95"][0]:
        return BEHIND
    return NO_DIFFERENCE


def _count(number: int, noun: str) -> str:
    """``"1 worker"``, ``"2 workers"``."""
    return f"{number} {noun}" if number == 1 else f"{number} {noun}s"


def _relative(ours: float, theirs: float) -> str:
    """``ours`` relative to ``theirs``: ``"+3.2 %"``."""
    if theirs == 0:
        return f"{ours - theirs:+.1f}"
    return f"{100 * (ours - theirs) / abs(theirs):+.1f} %"


def _interval(value: float, ci95: Sequence[float], spec: str) -> str:
    """``"value [low, high]"``, each number formatted with ``spec``."""
    return f"{value:{spec}} [{ci95[0]:{spec}}, {ci95[1]:{spec}}]"


def _summary_interval(summary: Mapping[str, Any]) -> str:
    """A summary's IQM and interval: ``"110.0 [105.0, 115.0]"``."""
    return _interval(summary["iqm"], summary["ci95"], ".1f")


def _rows(
    by_shift: Mapping[str, Mapping[str, Any]], key: str, cell: Callable[[Mapping[str, Any]], str]
) -> dict[str, list[str]]:
    """``{name: [one cell per shift]}`` of the entries ``by_shift[shift][key][name]`` (``"-"``
    where a shift lacks one)."""
    names = dict.fromkeys(name for shift in by_shift for name in by_shift[shift][key])
    return {
        name: [
            cell(by_shift[shift][key][name]) if name in by_shift[shift][key] else "-"
            for shift in by_shift
        ]
        for name in names
    }


def robustness_lines(task: Mapping[str, Any], severities: Sequence[float]) -> list[str]:
    """A task's robustness table (none where the suite grades no severities): per method and
    shift, the mean return at each severity and the robustness score's IQM and interval over
    seeds; then MCGD's probability of being more robust than each baseline."""
    robustness = task.get("robustness")
    if not robustness:
        return []
    grid = ", ".join(f"{severity:g}" for severity in severities)
    lines = [
        f"Robustness along severities {grid} (0: the standard world, 1: the shifted one): the "
        "area under each seed's return normalised by its standard world's, in percent "
        "(100: the shift costs nothing), IQM [95 % interval] over seeds; the returns are the "
        "seeds' mean at each severity.",
        "",
    ]
    shifts = list(next(iter(robustness.values())))
    rows = {
        method: [
            " / ".join(f"{value:.0f}" for value in scores[shift]["curve"])
            + f": {scores[shift]['iqm']:.1f} [{scores[shift]['ci95'][0]:.1f}, "
            f"{scores[shift]['ci95'][1]:.1f}]"
            for shift in shifts
        ]
        for method, scores in robustness.items()
    }
    lines += [*_table("method", rows, shifts), ""]
    if "mcgd" in robustness:
        for method, scores in robustness.items():
            if method == "mcgd":
                continue
            for shift in shifts:
                value, (low, high) = probability_of_improvement_interval(
                    [robustness["mcgd"][shift]["per_seed"]], [scores[shift]["per_seed"]]
                )
                lines.append(
                    f"- {shift}: P(MCGD more robust than {method}) = {value:.2f} "
                    f"[{low:.2f}, {high:.2f}]"
                )
        lines.append("")
    return lines


def _table(corner: str, rows: Mapping[str, Sequence[str]], shifts: Sequence[str]) -> list[str]:
    """A Markdown table with one column per shift of ``shifts``: ``corner`` heads the row
    names."""
    lines = [f"| {corner} | " + " | ".join(shifts) + " |", "|---|" + "---:|" * len(shifts)]
    return lines + [f"| {name} | " + " | ".join(cells) + " |" for name, cells in rows.items()]


def _cell(summary: Mapping[str, Any]) -> str:
    cell = format_cell(summary)
    if "normalized" in summary:
        cell += f", norm. {summary['normalized']['iqm']:.0f}"
    return cell
