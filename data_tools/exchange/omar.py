"""Converting an OMAR dataset folder into this suite's format.

OMAR (Pan et al. 2022) stores, for each agent ``i``, ``obs_i.npy (T, obs_dim)``,
``acs_i.npy (T, act_dim)``, ``rews_i.npy (T,)`` or ``(T, 1)``, ``next_obs_i.npy (T, obs_dim)`` and
``dones_i.npy (T,)`` or ``(T, 1)``, episodes contiguous. MPE has no terminal state, so its dones
are all zero and the runner cuts episodes every 25 steps: the boundaries are inferred from a
fixed episode length and checked against the data (``next_obs[t] == obs[t + 1]`` inside every
episode). Episode ends with ``dones`` set become terminations, the others truncations.

What the folder does not say is recorded as unknown: reset seeds ``-1``, generation seed
``-1``, no attributes. States are the concatenation of the agents' observations, the ``state()``
convention of this suite's MPE tasks; team rewards are the mean over agents.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import mcgd_envs
from data_tools.file_format.errors import CorruptDatasetError, MissingKeyError, SchemaError
from data_tools.file_format.writer import DatasetWriter
from data_tools.loading.env_fit import check_fits_env

OMAR_KINDS: tuple[str, ...] = ("obs", "acs", "rews", "next_obs", "dones")
_PER_STEP_KINDS = ("rews", "dones")
"""Kinds with one value per step, stored as ``(T,)`` or ``(T, 1)``."""
NEXT_OBS_TOLERANCE = 1e-6
"""Largest ``|next_obs[t] - obs[t + 1]|`` accepted inside an episode."""


def import_omar(
    directory: str | os.PathLike,
    output: str | os.PathLike,
    *,
    env_id: str,
    quality: str,
    episode_length: int = 25,
    agents: Sequence[str] | None = None,
    ref_returns: tuple[float, float] = (math.nan, math.nan),
    episodes_per_batch: int = 4096,
    created_by: str | None = None,
    overwrite: bool = False,
) -> Path:
    """Writes the OMAR folder ``directory`` as one dataset file at ``output``.

    Args:
        directory: folder with ``obs_i.npy, acs_i.npy, rews_i.npy, next_obs_i.npy, dones_i.npy``
            for agents ``i = 0 .. N-1``.
        output: the ``.h5`` file to write.
        env_id: a registered environment id, e.g. ``"mcgd/Spread-v0"``.
        quality: the data quality (one of :data:`data_tools.file_format.schema.QUALITIES`).
        episode_length: steps per episode (OMAR's MPE runner: 25).
        agents: agent names; default ``agent_0 .. agent_{N-1}``.
        ref_returns: ``(random, expert)`` reference team returns, NaN where unknown.
        episodes_per_batch: episodes converted and appended at once (bounds memory).
        created_by, overwrite: as for :class:`~data_tools.file_format.writer.DatasetWriter`.

    Returns:
        the path of the written file.

    Raises:
        FileNotFoundError: ``directory`` is not a folder.
        UnknownEnvironmentError: ``env_id`` is not registered.
        EnvMismatchError: the data's agent count, observation or action size is not
            ``env_id``'s (checked before anything is written).
        TargetExistsError: ``output`` exists and ``overwrite`` is false.
        MissingKeyError: a file of the layout is missing.
        SchemaError: shapes disagree, ``T`` is not a multiple of ``episode_length``, or the data
            contradicts the inferred episode boundaries.
    """
    folder = Path(directory)
    if not folder.is_dir():
        raise FileNotFoundError(f"No OMAR dataset folder at '{folder}'; check the path.")
    mcgd_envs.spec(env_id)
    arrays = _load_folder(folder)
    num_agents = len(arrays["obs"])
    num_transitions, obs_dim = arrays["obs"][0].shape
    check_fits_env(
        folder,
        env_id,
        {},
        num_agents=num_agents,
        obs_dim=obs_dim,
        act_dim=arrays["acs"][0].shape[1],
        state_dim=num_agents * obs_dim,
        fix="Pass the environment the data was recorded in as --env ('mcgd envs' lists them).",
    )
    if int(episode_length) < 1 or num_transitions % int(episode_length):
        raise SchemaError(
            folder,
            f"holds {num_transitions} transitions, not a multiple of the episode length "
            f"{episode_length}; pass the episode length the data was recorded with.",
        )
    names = list(agents) if agents is not None else [f"agent_{i}" for i in range(num_agents)]
    writer = DatasetWriter(
        output,
        env_id=env_id,
        agents=names,
        obs_dim=obs_dim,
        act_dim=arrays["acs"][0].shape[1],
        state_dim=num_agents * obs_dim,
        quality=quality,
        behavior_policy={"source": "OMAR", "folder": folder.name},
        seed=-1,
        ref_returns=ref_returns,
        created_by=created_by,
        overwrite=overwrite,
    )
    rows_per_batch = int(episode_length) * int(episodes_per_batch)
    with writer:
        for first in range(0, num_transitions, rows_per_batch):
            rows = slice(first, min(first + rows_per_batch, num_transitions))
            batch = {kind: _stack_agents(arrays[kind], rows, kind) for kind in OMAR_KINDS}
            writer.append_episodes(**_episodes(batch, int(episode_length), first, folder))
    return writer.path


def _load_folder(folder: Path) -> dict[str, list[np.ndarray]]:
    """Per kind, one memory-mapped array per agent, shapes checked."""
    num_agents = len(list(folder.glob("obs_*.npy")))
    if num_agents == 0:
        raise MissingKeyError(
            folder,
            "has no obs_0.npy; an OMAR folder holds obs_i, acs_i, rews_i, next_obs_i and dones_i "
            ".npy files for each agent i.",
        )
    arrays = {
        kind: [_load_array(folder / f"{kind}_{i}.npy") for i in range(num_agents)]
        for kind in OMAR_KINDS
    }
    num_transitions, obs_dim = _matrix_shape(folder / "obs_0.npy", arrays["obs"][0])
    act_dim = _matrix_shape(folder / "acs_0.npy", arrays["acs"][0])[1]
    expected = {
        "obs": (num_transitions, obs_dim),
        "acs": (num_transitions, act_dim),
        "next_obs": (num_transitions, obs_dim),
        "rews": (num_transitions,),
        "dones": (num_transitions,),
    }
    for kind, per_agent in arrays.items():
        for i, array in enumerate(per_agent):
            shape = array.shape
            if kind in _PER_STEP_KINDS and array.shape[1:] == (1,):
                shape = array.shape[:1]
            if shape != expected[kind]:
                raise SchemaError(
                    folder / f"{kind}_{i}.npy",
                    f"has shape {array.shape}, expected {expected[kind]} like agent 0's files "
                    "(every agent needs the same transitions and sizes)",
                )
    return arrays


def _load_array(file: Path) -> np.ndarray:
    if not file.is_file():
        raise MissingKeyError(
            file.parent, f"has no {file.name}; every agent needs all of {', '.join(OMAR_KINDS)}."
        )
    try:
        return np.load(file, mmap_mode="r", allow_pickle=False)
    except (OSError, ValueError) as error:
        raise CorruptDatasetError(file, f"is not a readable .npy array ({error}).") from None


def _matrix_shape(file: Path, array: np.ndarray) -> tuple[int, int]:
    if array.ndim != 2:
        raise SchemaError(file, f"has shape {array.shape}, expected (transitions, features).")
    return array.shape


def _stack_agents(per_agent: list[np.ndarray], rows: slice, kind: str) -> np.ndarray:
    """Float64 ``(T_b, N)`` for per-step kinds, ``(T_b, N, features)`` for the others."""
    columns = [np.asarray(array[rows], dtype=np.float64) for array in per_agent]
    if kind in _PER_STEP_KINDS:
        columns = [column.reshape(len(column)) for column in columns]
    return np.stack(columns, axis=1)


def _episodes(batch: dict[str, np.ndarray], length: int, first: int, folder: Path) -> dict:
    """The arguments of ``append_episodes`` for whole episodes of ``length`` steps."""
    rows, num_agents, obs_dim = batch["obs"].shape
    count = rows // length
    observations = batch["obs"].reshape(count, length, num_agents, obs_dim)
    following = batch["next_obs"].reshape(count, length, num_agents, obs_dim)
    gap = np.abs(following[:, :-1] - observations[:, 1:]).reshape(count, length - 1, -1).max(-1)
    mismatched = np.argwhere(gap > NEXT_OBS_TOLERANCE)
    if mismatched.size:
        episode, step = mismatched[0]
        t = first + int(episode) * length + int(step)
        raise SchemaError(
            folder,
            f"has next_obs[{t}] != obs[{t + 1}] (by {gap[episode, step]:.3g}) inside an episode of "
            f"{length} steps; pass the episode length the data was recorded with.",
        )
    dones = batch["dones"].reshape(count, length, num_agents)
    flags = (dones == 0) | (dones == 1)
    if not flags.all():
        episode, step, agent = np.argwhere(~flags)[0]
        raise SchemaError(
            folder / f"dones_{agent}.npy",
            f"holds {float(dones[episode, step, agent]):g} at transition "
            f"{first + int(episode) * length + int(step)}; a done flag is 0 or 1.",
        )
    done = dones == 1
    if done[:, :-1].any():
        episode, step, agent = np.argwhere(done[:, :-1])[0]
        raise SchemaError(
            folder / f"dones_{agent}.npy",
            f"marks transition {first + int(episode) * length + int(step)} as done inside an "
            f"episode of {length} steps; pass the episode length the data was recorded with.",
        )
    terminal = np.zeros((count, length), dtype=bool)
    terminal[:, -1] = done[:, -1].any(axis=-1)
    truncated = np.zeros((count, length), dtype=bool)
    truncated[:, -1] = ~terminal[:, -1]
    final_observations = following[:, -1]
    return {
        "lengths": np.full(count, length),
        "observations": batch["obs"],
        "actions": batch["acs"],
        "rewards": batch["rews"],
        "terminations": terminal.reshape(-1),
        "truncations": truncated.reshape(-1),
        "states": batch["obs"].reshape(rows, num_agents * obs_dim),
        "final_observations": final_observations,
        "final_states": final_observations.reshape(count, num_agents * obs_dim),
    }
