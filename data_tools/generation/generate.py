"""Dataset generation: roll out a behaviour level on ``vector_env`` and write an HDF5 file.

Episodes are played in waves of ``num_envs`` worlds; every wave resets with
``seed + first episode index``, so episode ``e`` is exactly the episode of a single env reset
with ``seed + e`` under the stored actions (what :func:`data_tools.loading.replay.replay_difference`
checks). Worlds whose episode ended early (Ant) wait for the wave to finish; nothing after an
episode's end is kept. The file is written through
:class:`~data_tools.file_format.writer.DatasetWriter`:
a temporary file renamed only when every episode is in, so an interrupted run leaves no file
that looks complete.
"""

from __future__ import annotations

import json
import math
import shlex
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

import mcgd_envs
from data_tools.behavior.catalogue import shipped_levels
from data_tools.behavior.levels import (
    RANDOM_LEVEL,
    REPLAY_LEVEL,
    ROLLOUT_NOISE,
    levels_of,
)
from data_tools.behavior.policy import BehaviorPolicy, load_shipped_policy
from data_tools.file_format.writer import DatasetWriter

ActionSource = Callable[[np.ndarray, np.ndarray, np.random.Generator], np.ndarray]
"""``act(observations (B, N, obs_dim), states (B, S), rng) -> actions (B, N, act_dim)``."""


@dataclass(frozen=True)
class BehaviorLevel:
    """The policies behind one quality level, in the order their episodes are generated.

    ``policies`` is empty for the random level (uniform actions).
    """

    name: str
    policies: tuple[BehaviorPolicy, ...]
    description: dict

    def action_sources(self, act_dim: int) -> list[ActionSource]:
        if not self.policies:
            return [lambda obs, states, rng: rng.uniform(-1.0, 1.0, (*obs.shape[:2], act_dim))]
        return [policy.act for policy in self.policies]


def load_level(env_id: str, quality: str) -> BehaviorLevel:
    """The shipped behaviour policies of ``quality`` for ``env_id``."""
    levels = levels_of(env_id)
    if quality not in levels:
        raise ValueError(f"unknown quality {quality!r} for {env_id}; choose one of {levels}.")
    if quality == RANDOM_LEVEL:
        return BehaviorLevel(quality, (), {"name": quality, "algorithm": "uniform random actions"})
    shipped = shipped_levels(env_id)
    family = mcgd_envs.spec(env_id).family
    entry = shipped["levels"][quality]
    if quality == REPLAY_LEVEL:
        files, noise = entry["files"], entry["noise_std"]
    else:
        files, noise = [entry["file"]], ROLLOUT_NOISE[family]
    policies = tuple(load_shipped_policy(env_id, file, noise) for file in files)
    description = {
        "name": quality,
        "algorithm": "MATD3",
        "noise_std": noise,
        "files": files,
        "sha256": [p.fingerprint for p in policies],
        "training_steps": shipped["training"]["total_steps"],
    }
    return BehaviorLevel(quality, policies, description)


def collect_wave(env, act: ActionSource, seed: int, rng: np.random.Generator) -> dict:
    """Plays one episode in every world of ``env`` (reset with ``seed``); returns the
    episodes' arrays, episode-major, ready for :meth:`DatasetWriter.append_episodes`."""
    observations, infos = env.reset(seed=seed)
    reports = infos.get("shift")
    shift = None if reports is None else shift_arrays(reports, getattr(env, "agent_joints", None))
    steps = []
    lengths = np.zeros(env.num_envs, dtype=np.int64)
    running = np.ones(env.num_envs, dtype=bool)
    final_obs = np.zeros_like(observations)
    final_states = np.zeros((env.num_envs, env.state_dim), np.float32)
    while running.any():
        states = env.state()
        attributes = env.attributes
        # stored as float32, so the env steps with exactly the stored values (replay is exact)
        actions = np.asarray(act(observations, states, rng), dtype=np.float32)
        next_obs, rewards, terminated, truncated, infos = env.step(actions)
        ended = running & (terminated | truncated)
        steps.append(
            (
                running.copy(),
                observations,
                states,
                actions,
                rewards,
                terminated,
                truncated,
                attributes,
            )
        )
        final_obs[ended] = infos["final_obs"][ended]
        final_states[ended] = infos["final_state"][ended]
        lengths += running
        running &= ~ended
        observations = next_obs
    return _episode_major(steps, lengths, final_obs, final_states, shift)


def _episode_major(steps, lengths, final_obs, final_states, shift) -> dict:
    """Reorders per-step batches ``(B, ...)`` into episodes laid end to end."""
    names = ("observations", "states", "actions", "rewards", "terminations", "truncations")
    stacked = {
        name: np.stack([step[i + 1] for step in steps], axis=1) for i, name in enumerate(names)
    }
    attribute_names = steps[0][-1]
    stacked_attributes = {
        name: np.stack([step[-1][name] for step in steps], axis=1) for name in attribute_names
    }
    keep = np.stack([step[0] for step in steps], axis=1)  # (B, T) inside the episode
    batch = {name: array[keep] for name, array in stacked.items()}
    batch["attributes"] = {name: array[keep] for name, array in stacked_attributes.items()}
    batch.update(lengths=lengths, final_observations=final_obs, final_states=final_states)
    if shift is not None:
        batch["shift"] = shift
    return batch


def shift_arrays(
    reports: list[dict], agent_joints: dict[str, tuple[str, ...]] | None = None
) -> dict[str, np.ndarray]:
    """Per-episode shift metadata as arrays: the dropout step, agent names as indices, and a
    dropped joint as its index among its agent's action entries (``agent_joints``: per agent,
    its joint names in action order)."""
    arrays = {"from_step": np.array([r["from_step"] for r in reports], np.int64)}
    if "dropout_agents" in reports[0] or "dropout_joints" in reports[0]:
        arrays["dropout_agents"] = np.array([_dropped_agent_indices(r) for r in reports])
    if "late_dropout_step" in reports[0]:
        arrays["late_dropout_step"] = np.array([r["late_dropout_step"] for r in reports], np.int64)
    if "dropout_agent" in reports[0]:
        arrays["dropout_agent_index"] = np.array(
            [int(r["dropout_agent"].rsplit("_", 1)[1]) for r in reports], np.int64
        )
    if "dropout_joint" in reports[0]:
        arrays["dropout_joint_index"] = np.array(
            [agent_joints[r["dropout_agent"]].index(r["dropout_joint"]) for r in reports],
            np.int64,
        )
    return arrays


def _dropped_agent_indices(report: dict) -> list[int]:
    """The agent indices a report of several dropped units names, in drop order (the late
    unit last): ``dropout_agents``, or the owners of ``dropout_joints``."""
    names = report.get("dropout_agents") or [owner for owner, _ in report["dropout_joints"]]
    return [int(name.rsplit("_", 1)[1]) for name in names]


def generate_command(
    env_id: str,
    quality: str,
    episodes: int,
    seed: int,
    out: Path,
    shift: str | None = None,
    shift_options: dict | None = None,
) -> str:
    """The ``mcgd data generate`` command that writes the same file as :func:`generate` with
    these arguments (and the default ``num_envs``), the output by its file name."""
    shifted = [] if shift is None else ["--shift", shift]
    if shift_options:
        shifted += ["--shift-options", json.dumps(shift_options, sort_keys=True)]
    arguments = ["--quality", quality, "--episodes", str(episodes), "--seed", str(seed)]
    return shlex.join(["mcgd", "data", "generate", env_id, *arguments, *shifted, "-o", out.name])


def generate(
    env_id: str,
    quality: str,
    episodes: int,
    seed: int,
    out: Path,
    shift: str | None = None,
    shift_options: dict | None = None,
    num_envs: int = 256,
    progress: bool = True,
    overwrite: bool = False,
    created_by: str | None = None,
) -> Path:
    """Writes ``episodes`` episodes of ``quality`` in ``env_id`` (optionally shifted, with the
    shift's ``shift_options``, e.g. its severity: both recorded as the file's env kwargs) to
    ``out``.

    Medium-replay splits the episodes evenly over its snapshots, in training order. The file
    records ``created_by`` as the command that made it (default: this process's command line;
    :func:`generate_command` gives the ``mcgd data generate`` line of the same file).
    """
    if episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}.")
    # The behaviour networks are tiny: one torch thread is several times faster than two
    # (thread hand-offs dominate), and leaves the other core to the environments.
    torch.set_num_threads(1)
    level = load_level(env_id, quality)
    if shift_options and shift is None:
        raise ValueError("--shift-options are the options of a shift; give --shift too.")
    env_kwargs = {} if shift is None else {"shift": shift}
    if shift_options:
        env_kwargs["shift_options"] = dict(shift_options)
    probe = mcgd_envs.vector_env(env_id, 1, **env_kwargs)
    sources = level.action_sources(probe.act_dim)
    rng = np.random.default_rng(seed)
    references = reference_returns(env_id)
    writer = DatasetWriter(
        out,
        env_id=env_id,
        agents=probe.possible_agents,
        obs_dim=probe.obs_dim,
        act_dim=probe.act_dim,
        state_dim=probe.state_dim,
        quality=quality,
        behavior_policy=level.description,
        seed=seed,
        env_kwargs=env_kwargs,
        attribute_shapes={name: value.shape[1:] for name, value in probe.attributes.items()},
        ref_returns=references,
        overwrite=overwrite,
        created_by=created_by,
    )
    per_source = math.ceil(episodes / len(sources))
    envs: dict[int, object] = {}
    with (
        writer,
        tqdm(
            total=episodes, disable=not progress, unit="episode", desc=f"{env_id} {quality}"
        ) as bar,
    ):
        done = 0
        while done < episodes:
            source = sources[min(done // per_source, len(sources) - 1)]
            width = min(num_envs, episodes - done, per_source - done % per_source)
            if width not in envs:
                envs[width] = mcgd_envs.vector_env(env_id, width, **env_kwargs)
            wave = collect_wave(envs[width], source, seed + done, rng)
            writer.append_episodes(**wave, seeds=seed + done + np.arange(width))
            done += width
            bar.update(width)
    return Path(out)


def reference_returns(env_id: str) -> tuple[float, float]:
    """(random, top level) mean team returns measured when the policies were exported; NaN
    where no policies are shipped."""
    try:
        shipped = shipped_levels(env_id)
    except FileNotFoundError:
        return (math.nan, math.nan)
    top = next(iter(shipped["levels"].values()))
    return (float(shipped["random_return"]), float(top["eval_return"]))
