"""Scoring a policy under shifts: the same policy, the same seeds, in the standard, the
attribute-shifted and the dropout worlds.

For every shift and every seed ``s``, the policy is reset with ``s`` and plays ``episodes``
episodes on ``vector_env`` worlds, at most :data:`MAX_WORLDS` at a time. Episode ``e`` of seed
``s`` is the one reset with ``s * episodes + e``, so seeds never share a start and the three
shifts of a seed start from the same states. The score of a seed is the mean team return of its
episodes; a shift's result is the mean and the standard deviation of the seeds' scores, their
interquartile mean and its 95 % bootstrap interval (:mod:`mcgd_envs.intervals`), and, where
reference returns are given, the same of the normalised scores
``100 * (score - random) / (expert - random)``.

Examples:
    >>> from mcgd_envs.policies import EnvInfo, RandomPolicy
    >>> policy = RandomPolicy(EnvInfo.of("mcgd/Spread-v0"))
    >>> results = evaluate_under_shifts("mcgd/Spread-v0", policy, episodes=2, seeds=[0, 1])
    >>> [len(results[shift]["per_seed"]) for shift in SHIFTS]
    [2, 2, 2]
"""

from __future__ import annotations

import datetime
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from tqdm import tqdm

from mcgd_envs.intervals import iqm_interval
from mcgd_envs.package_version import PACKAGE, package_version
from mcgd_envs.policies import (
    BatchedPolicy,
    EnvInfo,
    Policy,
    batched_act,
    call_policy,
    check_policy,
)
from mcgd_envs.registry import registered_ids, spec, vector_env
from mcgd_envs.rollout import run_episodes

SHIFTS = ("none", "attribute", "dropout")

MAX_WORLDS = 256
"""Most worlds stepped at once; more episodes per seed run in several batches."""

MAX_EPISODES = 1_000_000
"""Most episodes one evaluation plays, shifts x seeds x episodes (a million Spread episodes take
about an hour on two cores): more cannot be meant."""

METADATA = "metadata"
"""The key of the results' metadata, beside one key per shift."""


def evaluate_under_shifts(
    env_id: str,
    policy: Policy | BatchedPolicy,
    shifts: Sequence[str] = SHIFTS,
    episodes: int = 100,
    seeds: Sequence[int] = (0, 1, 2, 3, 4),
    reference_returns: tuple[float, float] | None = None,
    policy_name: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = False,
    shift_options: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, dict[str, Any]]:
    """Scores ``policy`` in ``env_id`` under each shift.

    Args:
        env_id: a base id such as ``"mcgd/Spread-v0"``.
        policy: a :class:`~mcgd_envs.policies.Policy` or
            :class:`~mcgd_envs.policies.BatchedPolicy` for the env's agents and sizes.
        shifts: any of ``"none"``, ``"attribute"``, ``"dropout"``.
        episodes: episodes per seed and shift.
        seeds: one score per seed, each a non-negative int.
        reference_returns: ``(random, expert)`` team returns for normalised scores, or ``None``.
        policy_name: how the metadata names the policy (default: its class name).
        env_kwargs: keyword arguments of every ``vector_env`` (besides ``shift``).
        progress: a progress bar of the episodes on stderr (where stderr is a terminal).
        shift_options: per shift of ``shifts`` (not ``"none"``), the ``shift_options`` of its
            envs, e.g. ``{"dropout": {"unit": "agent"}}`` to drop whole MuJoCo agents.

    Returns:
        ``{shift: {"mean", "std", "iqm", "ci95": [low, high], "per_seed": [one per seed],
        "per_episode": [per seed, its episodes' team returns]}}`` (:func:`summarize`; plus
        ``"normalized"`` with the keys of :func:`summarize` when ``reference_returns`` is
        given) and ``"metadata"``: env id and keyword arguments, policy name, shifts and
        their options, episodes, seeds, reference returns, package version and UTC date.
        Plain floats, ints and strings (ready for ``json.dumps``).

    Raises:
        ValueError: an unknown shift, no seeds, a negative seed, fewer than one episode, more
            than :data:`MAX_EPISODES` in all, equal reference returns, something that is no
            policy (:func:`~mcgd_envs.policies.check_policy`), or actions of the wrong type or
            shape or with NaN.
        PolicyCodeError: the policy's ``reset`` or ``act`` raised an exception.
    """
    name = policy_name or "policy"
    _check_arguments(env_id, shifts, episodes, seeds, reference_returns)
    shift_options = _checked_shift_options(env_id, shifts, shift_options or {})
    check_policy(policy, name)
    env_kwargs = dict(env_kwargs or {})
    act = batched_act(policy, EnvInfo.of(env_id, **env_kwargs), name)
    results: dict[str, dict[str, Any]] = {}
    with tqdm(
        total=len(shifts) * len(seeds) * int(episodes),
        desc=f"eval {env_id}",
        unit="episode",
        disable=None if progress else True,
    ) as bar:
        for shift in shifts:
            per_seed, per_episode = [], []
            for seed in seeds:
                call_policy(name, "reset", policy.reset, seed=int(seed))
                shift_kwargs = {**env_kwargs, **shift_options.get(shift, {})}
                returns = _episode_returns(
                    env_id, act, shift, int(seed), episodes, shift_kwargs, bar
                )
                per_seed.append(float(returns.mean()))
                per_episode.append(returns.astype(float).tolist())
            results[shift] = summarize(per_seed) | {"per_episode": per_episode}
            if reference_returns is not None:
                normalized = normalized_scores(per_seed, reference_returns)
                results[shift]["normalized"] = summarize(normalized)
    results[METADATA] = {
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "policy": policy_name or type(policy).__name__,
        "shifts": list(shifts),
        "shift_options": {
            shift: kwargs["shift_options"] for shift, kwargs in shift_options.items()
        },
        "episodes": int(episodes),
        "seeds": [int(seed) for seed in seeds],
        "reference_returns": _reference_record(reference_returns),
        "version": package_version(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
    return results


def summarize(per_seed: Sequence[float]) -> dict[str, Any]:
    """``{"mean", "std", "iqm", "ci95", "per_seed"}`` of per-seed scores: ``std`` over seeds
    (``ddof=0``), ``iqm`` their interquartile mean and ``ci95`` its ``[low, high]`` 95 %
    bootstrap interval (:func:`mcgd_envs.intervals.iqm_interval`)."""
    iqm, (low, high) = iqm_interval([np.asarray(per_seed, float)])
    return {
        "mean": float(np.mean(per_seed)),
        "std": float(np.std(per_seed)),
        "iqm": iqm,
        "ci95": [low, high],
        "per_seed": [float(score) for score in per_seed],
    }


def format_cell(summary: Mapping[str, Any]) -> str:
    """A :func:`summarize` summary as ``"mean ± std, IQM iqm [low, high]"``."""
    low, high = summary["ci95"]
    return (
        f"{summary['mean']:.1f} ± {summary['std']:.1f}, "
        f"IQM {summary['iqm']:.1f} [{low:.1f}, {high:.1f}]"
    )


def normalized_scores(
    returns: Sequence[float], reference_returns: tuple[float, float]
) -> list[float]:
    """``100 * (R - random) / (expert - random)`` for each team return ``R``."""
    random, expert = reference_returns
    return [100.0 * (float(value) - random) / (expert - random) for value in returns]


def shift_results(results: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The per-shift entries of :func:`evaluate_under_shifts`'s results (no metadata)."""
    return {shift: entry for shift, entry in results.items() if shift != METADATA}


def format_table(env_id: str, results_by_policy: Mapping[str, Mapping[str, Any]]) -> str:
    """A Markdown table, one row per policy and one column per shift, each cell the
    :func:`format_cell` of :func:`evaluate_under_shifts`'s results; a policy with normalised scores
    gets a second row of them."""
    shifts = list(shift_results(next(iter(results_by_policy.values()))))
    lines = [f"| {env_id} | " + " | ".join(shifts) + " |", "|---|" + "---:|" * len(shifts)]
    for name, results in results_by_policy.items():
        lines.append(_table_row(name, [results[shift] for shift in shifts]))
        if "normalized" in results[shifts[0]]:
            normalized = [results[shift]["normalized"] for shift in shifts]
            lines.append(_table_row(f"{name} (normalised)", normalized))
    return "\n".join(lines)


def format_markdown(results_by_policy: Mapping[str, Mapping[str, Any]]) -> str:
    """A Markdown report: a title, :func:`format_table`, and how the numbers were made (from
    the first policy's metadata)."""
    metadata = next(iter(results_by_policy.values()))[METADATA]
    table = format_table(metadata["env_id"], results_by_policy)
    return (
        f"# {metadata['env_id']} under shifts\n\n{table}\n\n{describe_scores(metadata)}\n\n"
        f"{PACKAGE} {metadata['version']}, {metadata['date']}.\n"
    )


def describe_scores(metadata: Mapping[str, Any]) -> str:
    """What the numbers of a results table are, from the results' metadata."""
    seeds = ", ".join(str(seed) for seed in metadata["seeds"])
    text = (
        f"Team return: mean ± std over seeds {seeds} of the mean over {metadata['episodes']} "
        "episodes per seed, then the seeds' interquartile mean (IQM) and its 95 % bootstrap "
        "interval [low, high] (wide with few seeds)."
    )
    references = metadata["reference_returns"]
    if references is not None:
        text += (
            " Normalised: 100 (return - random) / (expert - random), with random "
            f"{references['random']:.1f} and expert {references['expert']:.1f}."
        )
    return text


def _table_row(name: str, entries: Sequence[Mapping[str, Any]]) -> str:
    cells = [format_cell(entry) for entry in entries]
    return f"| {name} | " + " | ".join(cells) + " |"


def _episode_returns(
    env_id: str,
    act: Any,
    shift: str,
    seed: int,
    episodes: int,
    env_kwargs: dict[str, Any],
    bar: tqdm,
) -> np.ndarray:
    """Team returns ``(episodes,)`` of seed ``seed``, in batches of at most MAX_WORLDS, each
    counted on ``bar``."""
    returns = []
    for first in range(0, episodes, MAX_WORLDS):
        worlds = min(MAX_WORLDS, episodes - first)
        start = seed * episodes + first
        env = vector_env(env_id, worlds, seed=start, shift=shift, **env_kwargs)
        try:
            returns.append(run_episodes(env, act, seed=start).returns)
        finally:
            env.close()
        bar.update(worlds)
    return np.concatenate(returns)


def _checked_shift_options(
    env_id: str, shifts: Sequence[str], shift_options: Mapping[str, Mapping[str, Any]]
) -> dict[str, dict[str, Any]]:
    """``shift_options`` as ``{shift: {"shift_options": options}}`` keyword arguments, after
    building one env of each shift with them (which names any bad option)."""
    kwargs = {}
    for shift, options in shift_options.items():
        if shift not in shifts or shift == "none":
            raise ValueError(
                f"shift options are given for {shift!r}, which is not a shift evaluated here "
                f"({[name for name in shifts if name != 'none']})."
            )
        vector_env(env_id, 1, shift=shift, shift_options=options).close()
        kwargs[shift] = {"shift_options": dict(options)}
    return kwargs


def _check_arguments(
    env_id: str,
    shifts: Sequence[str],
    episodes: int,
    seeds: Sequence[int],
    reference_returns: tuple[float, float] | None,
) -> None:
    fixed = spec(env_id).kwargs.get("shift")
    if fixed is not None:
        module = spec(env_id).module
        base = [
            other
            for other in registered_ids()
            if spec(other).module == module and "shift" not in spec(other).kwargs
        ]
        raise ValueError(
            f"{env_id} fixes the shift {fixed!r}; evaluate its base id {base[0]!r} and choose "
            "the shifts with the shifts argument (--shift)."
        )
    unknown = [shift for shift in shifts if shift not in SHIFTS]
    if unknown or not shifts:
        found = f"unknown shift(s) {unknown}" if unknown else "no shift given"
        raise ValueError(f"{found}; choose from {list(SHIFTS)}.")
    if int(episodes) < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}.")
    if not seeds or min(seeds) < 0:
        raise ValueError(f"give one or more non-negative seeds, got {list(seeds)}.")
    total = len(shifts) * len(seeds) * int(episodes)
    if total > MAX_EPISODES:
        raise ValueError(
            f"{len(shifts)} shift(s) x {len(seeds)} seed(s) x {episodes} episodes is {total} "
            f"episodes, more than the {MAX_EPISODES} one evaluation plays; lower the episodes "
            "(--episodes) or give fewer seeds (--seeds) or shifts (--shift)."
        )
    if reference_returns is not None and reference_returns[0] == reference_returns[1]:
        raise ValueError(
            f"the reference returns are equal ({reference_returns[0]}); normalised scores need "
            "a random return below the expert's."
        )


def _reference_record(reference_returns: tuple[float, float] | None) -> dict[str, float] | None:
    if reference_returns is None:
        return None
    return {"random": float(reference_returns[0]), "expert": float(reference_returns[1])}
