"""Writing datasets: complete episodes are appended in batches; the file appears only on success.

The writer fills a temporary file beside the target
(:func:`data_tools.common.atomic.temporary_path`)
and publishes it onto the target when :meth:`DatasetWriter.close` succeeds
(:func:`data_tools.common.atomic.publish`: without ``overwrite``, a target that appeared meanwhile
is refused with :class:`~data_tools.common.atomic.TargetExistsError`, never replaced). An exception
(``KeyboardInterrupt`` included) inside its ``with`` block deletes the temporary file, so no file
that looks complete ever exists unless every episode was written; a full disk raises
:class:`~data_tools.common.atomic.NoSpaceError` naming the target and leaves nothing behind:

>>> with DatasetWriter("spread.h5", env_id="mcgd/Spread-v0", agents=names, obs_dim=18,
...                    act_dim=2, state_dim=54, quality="random",
...                    behavior_policy={"name": "uniform"}, seed=0) as writer:  # doctest: +SKIP
...     writer.append_episodes(lengths=[25, 25], observations=obs, ...)
"""

from __future__ import annotations

import contextlib
import math
import os
import shlex
import sys
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from data_tools.common.atomic import (
    NoSpaceError,
    check_target,
    is_no_space,
    no_space_as_error,
    publish,
    temporary_path,
)
from data_tools.file_format import checks
from data_tools.file_format.chunked_array import ChunkedArrayBuilder
from data_tools.file_format.errors import DatasetError, SchemaError
from data_tools.file_format.h5io import HDF5Output
from data_tools.file_format.metadata import DatasetMetadata
from data_tools.file_format.schema import (
    ATTRIBUTES_GROUP,
    EPISODES_GROUP,
    SHIFT_GROUP,
    Field,
    Layout,
)
from mcgd_envs.package_version import package_version

ArrayLike = Any

DERIVABLE_STATES = {
    "states": "observations",
    f"{EPISODES_GROUP}/final_states": f"{EPISODES_GROUP}/final_observations",
}
"""State array -> the observation array it equals, laid end to end, in MPE files."""


def command_line() -> str:
    """This process's command line as the user typed it: the program by its name, without
    the folder it was found in (``mcgd data generate ...``, not ``/usr/bin/mcgd ...``), so
    files carry no paths of the machine that wrote them."""
    program, *arguments = sys.argv or [""]
    return shlex.join([os.path.basename(program), *arguments])


class DatasetWriter:
    """Writes one dataset file from batches of complete episodes.

    Args:
        path: target file, conventionally ``*.h5``; its folder must exist.
        env_id: environment id, e.g. ``"mcgd/Spread-v0"``.
        agents: the ``N`` agent names, in the order of every array's agent axis.
        obs_dim, act_dim, state_dim: per-agent observation, per-agent action, state sizes.
        quality: one of :data:`data_tools.file_format.schema.QUALITIES`.
        behavior_policy: JSON-serialisable description of the behaviour policy.
        seed: generation seed (``-1`` if unknown).
        env_kwargs: JSON-serialisable keyword arguments of the environment.
        attribute_shapes: attribute name -> per-step shape, ``(N,)`` or ``()``.
        ref_returns: ``(random, expert)`` reference team returns; NaN where unknown.
        created_by: the command line to record; defaults to this process's
            (:func:`command_line`).
        compression: ``"gzip"`` (default, level 4 with byte shuffle), ``"lzf"`` or ``"none"``.
        overwrite: replace an existing file at ``path`` (on success only).

    Raises:
        TargetExistsError: ``path`` exists and ``overwrite`` is false (here, or at
            :meth:`close` if another writer published it meanwhile).
        FileNotFoundError: the folder of ``path`` does not exist.
        NoSpaceError: the disk filled up (here, in :meth:`append_episodes` or in :meth:`close`).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        env_id: str,
        agents: Sequence[str],
        obs_dim: int,
        act_dim: int,
        state_dim: int,
        quality: str,
        behavior_policy: Mapping[str, Any],
        seed: int,
        env_kwargs: Mapping[str, Any] | None = None,
        attribute_shapes: Mapping[str, tuple[int, ...]] | None = None,
        ref_returns: tuple[float, float] = (math.nan, math.nan),
        created_by: str | None = None,
        compression: str = "gzip",
        overwrite: bool = False,
    ) -> None:
        self.path = Path(path)
        self.layout = Layout(len(agents), obs_dim, act_dim, state_dim, attribute_shapes or {})
        self.metadata = DatasetMetadata(
            env_id=env_id,
            agents=tuple(agents),
            quality=quality,
            behavior_policy=behavior_policy,
            seed=seed,
            env_kwargs=env_kwargs or {},
            ref_random_return=ref_returns[0],
            ref_expert_return=ref_returns[1],
            created_by=command_line() if created_by is None else created_by,
            package_version=package_version(),
        )
        self.metadata.to_attrs()  # fails now, not at close, on values JSON cannot hold
        if not self.path.parent.is_dir():
            raise FileNotFoundError(
                f"Folder '{self.path.parent}' does not exist; create it before writing "
                f"'{self.path}'."
            )
        check_target(self.path, overwrite=overwrite)
        self._overwrite = overwrite
        self.temp_path = temporary_path(self.path)
        try:
            with no_space_as_error(self.path):
                self._output: HDF5Output | None = HDF5Output(self.temp_path)
        except BaseException:
            self.temp_path.unlink(missing_ok=True)
            raise
        self._file: h5py.File | None = self._output.file
        self._compression = compression
        self._fields = {**self.layout.transition_fields(), **self.layout.episode_fields()}
        self._arrays = {
            name: ChunkedArrayBuilder(self._file, name, row_field, compression)
            for name, row_field in self._fields.items()
        }
        self._shift_names: set[str] | None = None
        self._states_are_observations: bool | None = None  # settled by the first batch
        self.num_episodes = 0
        self.num_transitions = 0

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def append_episodes(
        self,
        *,
        lengths: ArrayLike,
        observations: ArrayLike,
        actions: ArrayLike,
        rewards: ArrayLike,
        terminations: ArrayLike,
        truncations: ArrayLike,
        states: ArrayLike,
        final_observations: ArrayLike,
        final_states: ArrayLike,
        team_rewards: ArrayLike | None = None,
        attributes: Mapping[str, ArrayLike] | None = None,
        seeds: ArrayLike | None = None,
        shift: Mapping[str, ArrayLike] | None = None,
    ) -> None:
        """Appends ``E`` complete episodes, ``T_b = sum(lengths)`` transitions, episode-major.

        Args:
            lengths: int ``(E,)``, each at least 1.
            observations: ``(T_b, N, obs_dim)``; ``observations[t]`` is what the agents saw
                before acting ``actions[t]``.
            actions: ``(T_b, N, act_dim)``.
            rewards: per-agent rewards ``(T_b, N)``.
            terminations, truncations: bool ``(T_b,)``; at least one of them set at each
                episode's last step, neither anywhere else.
            states: global states ``(T_b, state_dim)`` before each step.
            final_observations: ``(E, N, obs_dim)``, the observation after each episode's
                last step.
            final_states: ``(E, state_dim)``, the state after each episode's last step.
            team_rewards: ``(T_b,)``; defaults to the mean over agents of ``rewards`` (equal to
                the shared reward where all agents share one).
            attributes: every name of ``attribute_shapes`` -> ``(T_b, N)`` or ``(T_b,)``.
            seeds: int ``(E,)`` reset seeds that reproduce the episodes; ``-1`` if unknown
                (the default).
            shift: per-episode shift metadata, name -> ``(E, ...)`` numbers or bools (e.g.
                ``dropout_agent``); the first batch fixes the names, dtypes and shapes.

        Raises:
            SchemaError: a shape, dtype, flag or boundary is wrong, or a value is NaN or inf.
            NoSpaceError: the disk filled up (the temporary file is deleted).
        """
        if self._file is None:
            raise DatasetError(self.path, "is already closed; open a new DatasetWriter.")
        length = self._checked_lengths(lengths)
        rows, episodes = int(length.sum()), len(length)
        batch = {"rewards": self._checked("rewards", rewards, rows)}
        if team_rewards is None:
            team_rewards = batch["rewards"].mean(axis=1, dtype=np.float64)
        transitions = {
            "observations": observations,
            "actions": actions,
            "team_rewards": team_rewards,
            "terminations": terminations,
            "truncations": truncations,
            "states": states,
            **self._attribute_inputs(attributes),
        }
        for name, value in transitions.items():
            batch[name] = self._checked(name, value, rows)
        start = np.concatenate(([0], np.cumsum(length[:-1]))).astype(np.int64)
        self._raise_if(
            checks.done_flag_problem(batch["terminations"], batch["truncations"], start, length)
        )
        per_episode = {
            "start": start + self.num_transitions,
            "length": length,
            "seed": np.full(episodes, -1) if seeds is None else seeds,
            "return": checks.episode_sums(batch["team_rewards"], start),
            "agent_returns": checks.episode_sums(batch["rewards"], start),
            "final_observations": final_observations,
            "final_states": final_states,
        }
        for name, value in per_episode.items():
            path = f"{EPISODES_GROUP}/{name}"
            batch[path] = self._checked(path, value, episodes, leading_axis="episodes")
        batch.update(self._checked_shift(shift or {}, episodes))
        with self._writing():
            self._settle_state_storage(batch)
            for name, rows_of_batch in batch.items():
                if not (self._states_are_observations and name in DERIVABLE_STATES):
                    self._arrays[name].append(rows_of_batch)
        self.num_episodes += episodes
        self.num_transitions += rows

    def close(self) -> Path:
        """Writes the remaining rows and the attributes, then publishes the file onto ``path``.

        Returns:
            the path of the finished file.

        Raises:
            DatasetError: no episode was appended (nothing is written).
            TargetExistsError: ``path`` appeared meanwhile and ``overwrite`` is false (the
                file there is kept, this one is deleted).
            NoSpaceError: the disk filled up (nothing is left behind).
        """
        if self._file is None:
            return self.path
        if self.num_episodes == 0:
            self.abort()
            raise DatasetError(
                self.path, "received no episodes; nothing was written. Append episodes first."
            )
        with self._writing():
            for array in self._arrays.values():
                array.finish()
            attrs = self.metadata.finished(
                self.num_episodes, self.num_transitions, self._states_are_observations
            ).to_attrs()
            self._file.attrs.update(attrs)
            self._output.close()
        self._file = self._output = None
        return publish(self.temp_path, self.path, overwrite=self._overwrite)

    def abort(self) -> None:
        """Discards everything written: closes and deletes the temporary file."""
        if self._output is not None:
            self._output.discard()
            self._file = self._output = None
        self.temp_path.unlink(missing_ok=True)

    @contextlib.contextmanager
    def _writing(self) -> Iterator[None]:
        """Around writes to the file: raises the disk's failed write, if any (a full disk as
        :class:`NoSpaceError`), and on any exception (an interruption included) discards the
        file, whose state is unknown then."""
        try:
            yield
            self._output.raise_write_error()
        except BaseException as error:
            cause = self._output.write_error or error  # a failed write explains what followed
            self.abort()
            if is_no_space(cause):
                raise NoSpaceError(self.path) from cause
            if cause is not error:
                raise cause from error
            raise

    def _settle_state_storage(self, batch: dict[str, np.ndarray]) -> None:
        """Stores states only where they differ from the concatenated observations.

        The first batch decides; if a later batch breaks the equality, the states of the
        earlier batches are written out from their observations and storage continues normally.
        """
        derived = all(
            _same_bits(batch[state], batch[observation])
            for state, observation in DERIVABLE_STATES.items()
        )
        if self._states_are_observations is None:
            self._states_are_observations = derived
        elif self._states_are_observations and not derived:
            for state, observation in DERIVABLE_STATES.items():
                for block in self._arrays[observation].blocks():
                    self._arrays[state].append(block.reshape(len(block), -1))
            self._states_are_observations = False

    def _raise_if(self, problem: str | None) -> None:
        if problem is not None:
            raise SchemaError(self.path, f"cannot take this batch: {problem}.")

    def _checked(
        self, name: str, value: ArrayLike, rows: int, *, leading_axis: str = "transitions"
    ) -> np.ndarray:
        row_field = self._fields[name]
        array = np.asarray(value)
        self._raise_if(checks.shape_problem(name, array.shape, rows, row_field, leading_axis))
        self._raise_if(checks.dtype_problem(name, array.dtype, row_field, exact=False))
        self._raise_if(checks.value_problem(name, array))
        with np.errstate(over="ignore"):
            stored = array.astype(row_field.dtype, copy=False)
        problem = checks.finite_problem(name, stored)
        self._raise_if(problem and f"{problem}: values beyond the range of {row_field.dtype}")
        return stored

    def _checked_lengths(self, lengths: ArrayLike) -> np.ndarray:
        length = np.asarray(lengths)
        if length.ndim != 1 or length.size == 0 or length.dtype.kind not in "iu":
            self._raise_if(f"lengths {length!r}; pass a non-empty 1-D int array, one per episode")
        self._raise_if(checks.boundary_problem(np.cumsum(length) - length, length, length.sum()))
        return length.astype(np.int64)

    def _attribute_inputs(self, attributes: Mapping[str, ArrayLike] | None) -> dict[str, Any]:
        given, declared = set(attributes or {}), set(self.layout.attribute_shapes)
        if given != declared:
            self._raise_if(
                f"attributes {sorted(given)}, but the writer was opened with attribute_shapes "
                f"for {sorted(declared)}"
            )
        return {f"{ATTRIBUTES_GROUP}/{name}": value for name, value in (attributes or {}).items()}

    def _checked_shift(self, shift: Mapping[str, ArrayLike], episodes: int) -> dict[str, Any]:
        arrays = {f"{SHIFT_GROUP}/{name}": np.asarray(value) for name, value in shift.items()}
        if self._shift_names is None:
            for name, array in arrays.items():
                if array.dtype.kind not in "biuf":
                    self._raise_if(f"{name} of dtype {array.dtype}; shift arrays hold numbers")
                self._fields[name] = Field(array.shape[1:], array.dtype)
                self._arrays[name] = ChunkedArrayBuilder(
                    self._file, name, self._fields[name], self._compression
                )
            self._shift_names = set(arrays)
        if set(arrays) != self._shift_names:
            self._raise_if(
                f"shift arrays {sorted(arrays)}, but the first batch had "
                f"{sorted(self._shift_names)}"
            )
        return {
            name: self._checked(name, array, episodes, leading_axis="episodes")
            for name, array in arrays.items()
        }


def write_dataset(
    path: str | os.PathLike, episodes: Mapping[str, ArrayLike], **writer_options: Any
) -> Path:
    """Writes one dataset from one batch of episodes, with sizes read off the arrays.

    Args:
        path: target file.
        episodes: the keyword arguments of :meth:`DatasetWriter.append_episodes`.
        **writer_options: :class:`DatasetWriter` options except the sizes (``obs_dim``,
            ``act_dim``, ``state_dim``, ``attribute_shapes``), which come from ``episodes``.

    Returns:
        the path of the finished file.
    """
    observations = np.asarray(episodes["observations"])
    attributes = episodes.get("attributes") or {}
    sizes = {
        "obs_dim": observations.shape[-1],
        "act_dim": np.shape(episodes["actions"])[-1],
        "state_dim": np.shape(episodes["states"])[-1],
        "attribute_shapes": {name: np.shape(value)[1:] for name, value in attributes.items()},
    }
    with DatasetWriter(path, **sizes, **writer_options) as writer:
        writer.append_episodes(**episodes)
    return writer.path


def _same_bits(states: np.ndarray, observations: np.ndarray) -> bool:
    """Whether ``states (K, S)`` hold exactly the bits of ``observations (K, N, D)``, S = N * D."""
    if states.shape[1:] != (int(np.prod(observations.shape[1:])),):
        return False
    laid_out = np.ascontiguousarray(observations).reshape(states.shape)
    return np.array_equal(np.ascontiguousarray(states).view(np.uint32), laid_out.view(np.uint32))
