"""``mcgd eval``'s work: any policy spec scored under shifts, and the report files.

A spec is a run directory of ``mcgd train`` (loaded here, whatever algorithm trained it), a
shipped behaviour level of the task (``TRAINED_LEVELS``, played without its rollout noise), or
``"random"`` / ``"module:factory"`` (resolved by :func:`mcgd_envs.policies.resolve_policy`). An
existing directory always counts as a run directory, even when its name is a level's. The
scores come from :func:`mcgd_envs.evaluation.evaluate_under_shifts`; the normalised scores use
the reference returns that generated datasets record
(:func:`data_tools.generation.generate.reference_returns`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from data_tools.common.atomic import write_atomically
from mcgd_envs.evaluation import evaluate_under_shifts, format_markdown
from mcgd_envs.policies import RANDOM_POLICY, BatchedPolicy, EnvInfo, Policy, resolve_policy
from mcgd_envs.robustness import evaluate_severities, format_robustness, plot_robustness

TRAINED_LEVELS = ("expert", "medium", "good", "poor")
"""Names of the shipped behaviour levels with a policy file (MPE: expert, medium; MuJoCo: good,
medium, poor); ``random`` is the uniform random policy of every task."""


def evaluate_policy(
    spec: str,
    env_id: str | None,
    shifts: Sequence[str],
    episodes: int,
    seeds: Sequence[int],
    progress: bool = False,
    shift_options: dict[str, dict[str, Any]] | None = None,
    device: Any = "cpu",
    acting: dict[str, Any] | None = None,
    severities: Sequence[float] | None = None,
) -> dict[str, dict[str, Any]]:
    """The results of :func:`mcgd_envs.evaluation.evaluate_under_shifts` for ``spec``, or with
    ``severities`` those of :func:`mcgd_envs.robustness.evaluate_severities` along them.

    Args:
        spec: a run directory, a shipped level, ``"random"`` or ``"module:factory"``.
        env_id: the environment; ``None`` only for a run directory (its training env).
        shifts, episodes, seeds, progress, shift_options: as for ``evaluate_under_shifts``.
        device: where a run directory's agent acts (``"cpu"``, ``"cuda"``, ``"auto"``);
            other specs ignore it.
        acting: fields of how a run directory's agent acts, replacing its config's (MCGD's
            sampler, Diffusion-QL's ``action_samples``); recorded as the metadata's
            ``"acting"``.

    Raises:
        FileNotFoundError, ValueError: see :func:`resolve_agent_policy`, and bad arguments.
    """
    policy, env = resolve_agent_policy(spec, env_id, device, acting)
    if severities is None:
        evaluate, grid = evaluate_under_shifts, ()
    else:
        evaluate, grid = evaluate_severities, (severities,)
    results = evaluate(
        env.env_id,
        policy,
        *grid,
        shifts=shifts,
        episodes=episodes,
        seeds=seeds,
        reference_returns=known_reference_returns(env.env_id),
        policy_name=spec,
        env_kwargs=env.env_kwargs,
        progress=progress,
        shift_options=shift_options,
    )
    if acting:
        results["metadata"]["acting"] = dict(acting)
    return results


def resolve_agent_policy(
    spec: str, env_id: str | None, device: Any = "cpu", acting: dict[str, Any] | None = None
) -> tuple[Policy | BatchedPolicy, EnvInfo]:
    """The policy ``spec`` names and the environment it will be scored in.

    A run directory is tried first (its agent acting on ``device``, with ``acting`` replacing
    fields of how it acts); its env defaults to the training env, with the dataset's keyword
    arguments (also used when ``env_id`` names that env).

    Raises:
        FileNotFoundError: ``spec`` is neither an existing path, ``"random"``, nor
            ``"module:factory"``.
        ValueError: no ``env_id`` for a spec that is not a run directory; an unknown env id; an
            env whose sizes differ from the run's; see also ``resolve_policy``.
    """
    if not Path(spec).is_dir() and (spec in (RANDOM_POLICY, *TRAINED_LEVELS) or ":" in spec):
        if env_id is None:
            raise ValueError(
                f"policy {spec!r} needs --env (only a run directory knows its environment); "
                "'mcgd envs' lists the ids."
            )
        if acting:
            raise ValueError(
                f"--acting changes how a trained agent acts; policy {spec!r} is not a run "
                "directory of 'mcgd train'. Leave --acting out."
            )
        env = EnvInfo.of(env_id)
        if spec in TRAINED_LEVELS:
            return shipped_behavior(env_id, spec), env
        return resolve_policy(spec, env), env
    if not Path(spec).exists():
        raise FileNotFoundError(
            f"policy {spec!r} does not exist as a run directory and is neither 'random', a "
            f"shipped level {TRAINED_LEVELS} nor 'module:factory'; pass the --out directory of "
            "'mcgd train', 'random', a level, or e.g. 'my_policy:make_policy'."
        )
    from mcgd_agent.training.algorithms import load_policy

    policy = load_policy(spec, device=device, acting=acting)
    task = policy.task
    env_id = task.env_id if env_id is None else env_id
    env = EnvInfo.of(env_id, **(dict(task.env_kwargs) if env_id == task.env_id else {}))
    found = (len(env.agents), env.obs_dim, env.act_dim)
    expected = (task.num_agents, task.obs_dim, task.act_dim)
    if found != expected:
        raise ValueError(
            f"{env_id} has {found[0]} agents with observations of {found[1]} and actions of "
            f"{found[2]}, but the policy was trained on {task.env_id} with {expected[0]}, "
            f"{expected[1]} and {expected[2]}; evaluate it in a matching environment."
        )
    return policy, env


def shipped_behavior(env_id: str, level: str) -> Any:
    """The noiseless :class:`~data_tools.behavior.policy.BehaviorPolicy` of a shipped level.

    Raises:
        FileNotFoundError: no behaviour policies are shipped for ``env_id``.
        ValueError: ``env_id``'s family has no such trained level.
    """
    from data_tools.behavior.levels import RANDOM_LEVEL, REPLAY_LEVEL, levels_of
    from data_tools.behavior.policy import BehaviorPolicy

    trained = [name for name in levels_of(env_id) if name not in (RANDOM_LEVEL, REPLAY_LEVEL)]
    if level not in trained:
        raise ValueError(
            f"{env_id} has no behaviour level {level!r}; its shipped levels are {trained} "
            "(or 'random')."
        )
    return BehaviorPolicy.shipped(env_id, level)


def known_reference_returns(env_id: str) -> tuple[float, float] | None:
    """``(random, expert)`` team returns of ``env_id``'s shipped behaviour policies, the ones
    its generated datasets record; ``None`` where none are shipped."""
    from data_tools.generation.generate import reference_returns

    references = reference_returns(env_id)
    return None if any(math.isnan(value) for value in references) else references


def write_reports(
    results: dict[str, Any],
    json_path: str | os.PathLike | None = None,
    markdown_path: str | os.PathLike | None = None,
    plot_path: str | os.PathLike | None = None,
    overwrite: bool = True,
) -> None:
    """Writes the results as JSON, a Markdown report and a bar chart, each atomically and
    only where a path is given (replacing a file there only if ``overwrite``).

    Raises:
        TargetExistsError: a file is at one of the paths and ``overwrite`` is false.
    """
    name = results["metadata"]["policy"]
    graded = "curves" in results  # robustness curves (evaluate_severities)
    if json_path:
        text = json.dumps(results, indent=2) + "\n"
        write_atomically(
            json_path, lambda temporary: temporary.write_text(text), overwrite=overwrite
        )
    if markdown_path:
        markdown = (format_robustness if graded else format_markdown)({name: results})
        write_atomically(
            markdown_path, lambda temporary: temporary.write_text(markdown), overwrite=overwrite
        )
    if plot_path:
        from mcgd_envs.score_plot import plot_shift_scores

        draw = plot_robustness if graded else plot_shift_scores
        write_atomically(
            plot_path, lambda temporary: draw({name: results}, temporary), overwrite=overwrite
        )
