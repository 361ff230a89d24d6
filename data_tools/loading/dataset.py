"""Loading a dataset: :func:`load` returns an :class:`OfflineDataset` of checked arrays.

>>> dataset = load("spread-expert.h5")  # doctest: +SKIP
>>> batch = dataset.sample(256, np.random.default_rng(0))  # doctest: +SKIP
>>> batch["next_observations"].shape  # doctest: +SKIP
(256, 3, 18)

A batch (from :meth:`OfflineDataset.sample`, :meth:`~OfflineDataset.gather`,
:meth:`~OfflineDataset.iter_chunks`) is a dict with leading dim ``K`` (rows asked for):
``observations (K, N, obs_dim)``, ``actions (K, N, act_dim)``, ``rewards (K, N)``,
``team_rewards (K,)``, ``terminations (K,)``, ``truncations (K,)``, ``states (K, state_dim)``,
``next_observations (K, N, obs_dim)``, ``next_states (K, state_dim)`` and ``attributes``, a dict
name -> ``(K, N)`` or ``(K,)``.

With ``in_memory=False`` the file stays open and nothing but the episode table is read up front:
use :meth:`~OfflineDataset.iter_chunks` to stream it, or :meth:`~OfflineDataset.sample`, which
decompresses every chunk a batch touches (slow for random batches over big files; prefer
shuffling inside chunks from :meth:`~OfflineDataset.iter_chunks`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from functools import cached_property
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from data_tools.file_format import checks
from data_tools.file_format.episodes import EpisodeTable
from data_tools.file_format.errors import (
    REGENERATE_HINT,
    DatasetError,
    EnvMismatchError,
    SchemaError,
)
from data_tools.file_format.h5io import gather_rows, open_for_reading, reading_errors_as_corrupt
from data_tools.file_format.metadata import DatasetMetadata
from data_tools.file_format.reader import read_structure
from data_tools.file_format.schema import ATTRIBUTES_GROUP, Layout
from data_tools.loading.env_fit import check_fits_env
from mcgd_envs.sizes import check_fits_memory, checked_count

if TYPE_CHECKING:
    from torch.utils.data import DataLoader

    from data_tools.loading.sequences import SequenceView
    from data_tools.loading.torch_adapter import TransitionDataset

STORED_KEYS: tuple[str, ...] = (
    "observations",
    "actions",
    "rewards",
    "team_rewards",
    "terminations",
    "truncations",
    "states",
)
NEXT_KEYS: Mapping[str, tuple[str, str]] = {
    "next_observations": ("observations", "final_observations"),
    "next_states": ("states", "final_states"),
}
"""Derived key -> (stored array it is read from, episode-table array used at episode ends)."""
BATCH_KEYS: tuple[str, ...] = (*STORED_KEYS, *NEXT_KEYS, "attributes")
DERIVED_STATES: Mapping[str, str] = {
    "states": "observations",
    "next_states": "next_observations",
}
"""Where states come from in a file whose states are its observations laid end to end."""

RowFetcher = Callable[[str, np.ndarray], np.ndarray]
"""``fetch(path, indices)`` -> rows ``indices`` of the stored array at ``path``."""


class OfflineDataset:
    """A loaded dataset: metadata, the episode table, and the transitions.

    Build it with :func:`load`. Arrays have leading dim ``T`` (transitions, time order,
    episodes contiguous); ``N`` is the number of agents.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        metadata: DatasetMetadata,
        layout: Layout,
        episodes: EpisodeTable,
        arrays: Mapping[str, np.ndarray] | None,
        file: h5py.File | None,
    ) -> None:
        self.path = os.fspath(path)
        self.metadata = metadata
        self.layout = layout
        self.episodes = episodes
        self._arrays = arrays
        self._file = file

    # ----------------------------------------------------------------- metadata
    env_id = property(lambda self: self.metadata.env_id, doc="Environment id.")
    env_kwargs = property(lambda self: dict(self.metadata.env_kwargs), doc="Env keyword args.")
    quality = property(lambda self: self.metadata.quality, doc="Data quality label.")
    agents = property(lambda self: self.metadata.agents, doc="The N agent names.")
    behavior_policy = property(
        lambda self: dict(self.metadata.behavior_policy), doc="How the actions were chosen."
    )
    format_version = property(lambda self: self.metadata.format_version, doc="Layout version.")
    ref_random_return = property(
        lambda self: self.metadata.ref_random_return, doc="Random team return (NaN: unknown)."
    )
    ref_expert_return = property(
        lambda self: self.metadata.ref_expert_return, doc="Expert team return (NaN: unknown)."
    )
    num_episodes = property(lambda self: self.metadata.num_episodes, doc="E.")
    num_transitions = property(lambda self: self.metadata.num_transitions, doc="T.")
    num_agents = property(lambda self: self.layout.num_agents, doc="N.")
    obs_dim = property(lambda self: self.layout.obs_dim, doc="Per-agent observation size.")
    act_dim = property(lambda self: self.layout.act_dim, doc="Per-agent action size.")
    state_dim = property(lambda self: self.layout.state_dim, doc="Global state size.")
    attribute_names = property(
        lambda self: tuple(self.layout.attribute_shapes), doc="Names of the attributes."
    )

    @property
    def in_memory(self) -> bool:
        """Whether the arrays were read into memory (else they are read from the open file)."""
        return self._arrays is not None

    def __len__(self) -> int:
        return self.num_transitions

    def __repr__(self) -> str:
        return (
            f"OfflineDataset({self.path!r}, env_id={self.env_id!r}, quality={self.quality!r}, "
            f"transitions={self.num_transitions}, episodes={self.num_episodes})"
        )

    # ------------------------------------------------------------ whole arrays
    observations = property(lambda self: self._whole("observations"), doc="(T, N, obs_dim)")
    actions = property(lambda self: self._whole("actions"), doc="(T, N, act_dim)")
    rewards = property(lambda self: self._whole("rewards"), doc="per-agent rewards (T, N)")
    team_rewards = property(lambda self: self._whole("team_rewards"), doc="(T,)")
    terminations = property(lambda self: self._whole("terminations"), doc="bool (T,)")
    truncations = property(lambda self: self._whole("truncations"), doc="bool (T,)")
    states = property(lambda self: self._whole("states"), doc="(T, state_dim)")

    @property
    def attributes(self) -> dict[str, np.ndarray]:
        """Attribute name -> ``(T, N)`` per-agent or ``(T,)`` world values in force at each step."""
        return {name: self._whole(f"{ATTRIBUTES_GROUP}/{name}") for name in self.attribute_names}

    @cached_property
    def next_observations(self) -> np.ndarray:
        """``(T, N, obs_dim)``: ``observations[t + 1]`` inside an episode, the episode's
        ``final_observations`` at its last step. Built on first access (a copy)."""
        return self._all_rows("next_observations")

    @cached_property
    def next_states(self) -> np.ndarray:
        """``(T, state_dim)``, derived like :attr:`next_observations`."""
        return self._all_rows("next_states")

    @property
    def episode_returns(self) -> np.ndarray:
        """Team return of each episode, float64 ``(E,)``."""
        return self.episodes.returns

    def normalized_score(self, returns: Any) -> Any:
        """``100 * (R - R_random) / (R_expert - R_random)`` with this file's reference returns.

        Args:
            returns: team returns, a number or an array.

        Raises:
            DatasetError: a reference return is unknown (NaN) or the two are equal.
        """
        low, high = self.ref_random_return, self.ref_expert_return
        if not (np.isfinite(low) and np.isfinite(high)):
            raise DatasetError(
                self.path,
                f"has no reference returns (ref_random_return={low}, ref_expert_return={high}); "
                "normalised scores need both. Record them when writing (ref_returns=...).",
            )
        if low == high:
            raise DatasetError(self.path, f"has equal reference returns ({low}); cannot normalise.")
        return 100.0 * (np.asarray(returns, dtype=np.float64) - low) / (high - low)

    # ------------------------------------------------------------------ batches
    def sample(
        self, batch_size: int, rng: np.random.Generator, keys: Sequence[str] | None = None
    ) -> dict[str, Any]:
        """``batch_size`` transitions drawn uniformly with replacement.

        Args:
            batch_size: rows ``K``.
            rng: the generator drawing the indices; the same state gives the same batch in
                memory and on disk.
            keys: subset of :data:`BATCH_KEYS` (default all).

        Raises:
            ValueError: ``batch_size`` is not an integer of at least 1, or its batch cannot fit
                in the memory available.
        """
        batch_size = checked_count(batch_size, "batch_size")
        check_fits_memory(
            batch_size, self.transition_bytes, f"transitions of '{self.path}'", "transitions"
        )
        indices = rng.integers(0, self.num_transitions, size=batch_size)
        return self._assemble(indices, self._checked_keys(keys), self._fetch_rows)

    @property
    def transition_bytes(self) -> int:
        """About what one sampled transition of every key takes in memory, with the copies
        made while it is assembled (an upper estimate)."""
        layout = self.layout
        per_step = 2 * layout.num_agents * layout.obs_dim + 2 * layout.state_dim
        per_step += layout.num_agents * (layout.act_dim + 1) + 8
        return 3 * 4 * per_step

    def gather(self, indices: np.ndarray, keys: Sequence[str] | None = None) -> dict[str, Any]:
        """The transitions at ``indices`` (int ``(K,)``, any order, repeats allowed)."""
        indices = np.asarray(indices, dtype=np.int64)
        if indices.size and (indices.min() < 0 or indices.max() >= self.num_transitions):
            raise IndexError(f"transition indices must lie in [0, {self.num_transitions}).")
        return self._assemble(indices, self._checked_keys(keys), self._fetch_rows)

    def iter_chunks(self, size: int, keys: Sequence[str] | None = None) -> Iterator[dict[str, Any]]:
        """Consecutive batches of ``size`` transitions (the last may be shorter), in order.

        Each batch reads one contiguous slice per array, so this streams files larger than
        memory when opened with ``in_memory=False``.
        """
        if int(size) < 1:
            raise ValueError(f"size must be at least 1, got {size}.")
        wanted = self._checked_keys(keys)
        for start in range(0, self.num_transitions, int(size)):
            stop = min(start + int(size), self.num_transitions)
            yield self._assemble(np.arange(start, stop), wanted, self._slice_fetcher(start, stop))

    def sequences(self, length: int, stride: int = 1) -> SequenceView:
        """Fixed-length windows inside episodes; see
        :class:`data_tools.loading.sequences.SequenceView`."""
        from data_tools.loading.sequences import SequenceView

        return SequenceView(self, length, stride)

    # -------------------------------------------------------------------- torch
    def torch_dataset(self) -> TransitionDataset:
        """A map-style ``torch.utils.data.Dataset`` of single transitions (dicts of tensors)."""
        from data_tools.loading.torch_adapter import TransitionDataset

        return TransitionDataset(self)

    def dataloader(
        self, batch_size: int, shuffle: bool = True, seed: int = 0, drop_last: bool = False
    ) -> DataLoader:
        """A ``torch.utils.data.DataLoader`` of batches (dicts of tensors, leading dim
        ``batch_size``); with ``shuffle``, the order is fixed by ``seed``."""
        from data_tools.loading.torch_adapter import make_dataloader

        return make_dataloader(self, batch_size, shuffle, seed, drop_last)

    def to_tensors(self, device: Any = "cpu") -> dict[str, Any]:
        """Every transition array as a torch tensor on ``device`` (keys of :data:`BATCH_KEYS`)."""
        from data_tools.loading.torch_adapter import batch_to_tensors

        return batch_to_tensors(self.gather(np.arange(self.num_transitions)), device)

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Closes the file of an ``in_memory=False`` dataset (no-op in memory)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> OfflineDataset:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # ---------------------------------------------------------------- internals
    def _whole(self, name: str) -> np.ndarray:
        if self._arrays is None:
            raise DatasetError(
                self.path,
                "was loaded with in_memory=False, so whole arrays are not in memory; use "
                "iter_chunks() or sample(), or load it with in_memory=True.",
            )
        if name == "states" and self.layout.states_are_observations:
            return self._arrays["observations"].reshape(self.num_transitions, -1)
        return self._arrays[name]

    def _all_rows(self, key: str) -> np.ndarray:
        self._whole(NEXT_KEYS[key][0])
        return self.gather(np.arange(self.num_transitions), [key])[key]

    def _checked_keys(self, keys: Sequence[str] | None) -> tuple[str, ...]:
        if keys is None:
            return BATCH_KEYS
        unknown = [key for key in keys if key not in BATCH_KEYS]
        if unknown:
            raise ValueError(f"unknown batch keys {unknown}; choose from {list(BATCH_KEYS)}.")
        return tuple(keys)

    def _fetch_rows(self, name: str, indices: np.ndarray) -> np.ndarray:
        if self._arrays is not None:
            return self._arrays[name].take(indices, axis=0)
        with reading_errors_as_corrupt(self.path):
            return gather_rows(self._open_file()[name], indices)

    def _slice_fetcher(self, start: int, stop: int) -> RowFetcher:
        stop = min(stop + 1, self.num_transitions)  # one more row: the successor of the last

        def fetch(name: str, indices: np.ndarray) -> np.ndarray:
            if self._arrays is not None:
                block = self._arrays[name][start:stop]
            else:
                with reading_errors_as_corrupt(self.path):
                    block = self._open_file()[name][start:stop]
            return block[indices - start]

        return fetch

    def _open_file(self) -> h5py.File:
        if self._file is None:
            raise DatasetError(self.path, "was closed; load it again.")
        return self._file

    def _assemble(
        self, indices: np.ndarray, keys: tuple[str, ...], fetch: RowFetcher
    ) -> dict[str, Any]:
        if not self.layout.states_are_observations:
            return self._assemble_stored(indices, keys, fetch)
        wanted = {DERIVED_STATES.get(key, key) for key in keys}
        batch = self._assemble_stored(indices, tuple(k for k in BATCH_KEYS if k in wanted), fetch)
        for key, source in DERIVED_STATES.items():
            if key in keys:
                batch[key] = batch[source].reshape(len(indices), -1).copy()
        return {key: batch[key] for key in keys}

    def _assemble_stored(
        self, indices: np.ndarray, keys: tuple[str, ...], fetch: RowFetcher
    ) -> dict[str, Any]:
        batch: dict[str, Any] = {}
        if any(key in NEXT_KEYS for key in keys):
            following, is_last, last_episode = self.episodes.successors(indices)
        for next_key, (name, final_name) in NEXT_KEYS.items():
            if next_key in keys:
                rows = fetch(name, np.concatenate([indices, following]))
                current, after = rows[: len(indices)], rows[len(indices) :]
                after[is_last] = getattr(self.episodes, final_name)[last_episode]
                batch[next_key] = after
                if name in keys:
                    batch[name] = current
        for key in keys:
            if key == "attributes":
                batch[key] = {
                    name: fetch(f"{ATTRIBUTES_GROUP}/{name}", indices)
                    for name in self.attribute_names
                }
            elif key not in batch:
                batch[key] = fetch(key, indices)
        return {key: batch[key] for key in keys}


def load(
    path: str | os.PathLike, *, in_memory: bool = True, env_id: str | None = None
) -> OfflineDataset:
    """Opens and checks a dataset file.

    Args:
        path: the ``.h5`` file.
        in_memory: read every array into memory (checking all values are finite); with
            ``False`` the file stays open, only the episode table and the flag and reward
            arrays are read (to check them), and batches are read on demand.
        env_id: if given, the environment id the file must hold.

    Raises:
        FileNotFoundError: no file at ``path``.
        EnvMismatchError: the file's env id is not ``env_id``, is not registered, or its
            agent count, observation, action or state size is not the env's.
        CorruptDatasetError, MissingKeyError, UnsupportedFormatVersionError, SchemaError: see
            :mod:`data_tools.file_format.errors`.
    """
    file = open_for_reading(path)
    try:
        with reading_errors_as_corrupt(path):
            structure = read_structure(file, path)
            _check_env_id(structure.metadata.env_id, env_id, path)
            _check_fits_its_env(structure.metadata, structure.layout, path)
            arrays = _read_checked_arrays(file, structure.layout, path) if in_memory else None
    except BaseException:
        file.close()
        raise
    if in_memory:
        file.close()
    dataset_file = None if in_memory else file
    return OfflineDataset(
        path, structure.metadata, structure.layout, structure.episodes, arrays, dataset_file
    )


def _check_env_id(found: str, expected: str | None, path: str | os.PathLike) -> None:
    if expected is not None and found != expected:
        raise EnvMismatchError(
            path,
            f"holds data of {found!r}, not {expected!r}. Use a dataset recorded in {expected!r}, "
            f"or expect {found!r}.",
        )


def _check_fits_its_env(metadata: DatasetMetadata, layout: Layout, path: str | os.PathLike) -> None:
    check_fits_env(
        path,
        metadata.env_id,
        metadata.env_kwargs,
        num_agents=layout.num_agents,
        obs_dim=layout.obs_dim,
        act_dim=layout.act_dim,
        state_dim=layout.state_dim,
        fix=REGENERATE_HINT,
    )


def _read_checked_arrays(
    file: h5py.File, layout: Layout, path: str | os.PathLike
) -> dict[str, np.ndarray]:
    arrays = {}
    for name in layout.transition_fields():
        arrays[name] = file[name][()]
        problem = checks.value_problem(name, arrays[name])
        if problem is not None:
            raise SchemaError(path, f"has {problem}. " + REGENERATE_HINT)
    return arrays
