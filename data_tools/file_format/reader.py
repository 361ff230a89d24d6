"""Reading a dataset file's structure, checked: attributes, array names, shapes and dtypes, the
episode table, the done flags and the returns.

Every array is checked here except for non-finite values in the large transition arrays, which
the loader checks as it reads them (``in_memory=True``) and :func:`data_tools.validate` checks
chunk by chunk.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import h5py

from data_tools.file_format import checks
from data_tools.file_format.episodes import EpisodeTable
from data_tools.file_format.errors import REGENERATE_HINT, MissingKeyError, SchemaError
from data_tools.file_format.metadata import DatasetMetadata
from data_tools.file_format.schema import (
    ATTRIBUTES_GROUP,
    EPISODES_GROUP,
    SHIFT_GROUP,
    Field,
    Layout,
)


@dataclass(frozen=True)
class FileStructure:
    """What :func:`read_structure` found.

    Attributes:
        metadata: the file attributes.
        layout: the sizes read off the arrays.
        episodes: the episode table, in memory.
    """

    metadata: DatasetMetadata
    layout: Layout
    episodes: EpisodeTable

    @property
    def num_transitions(self) -> int:
        return self.metadata.num_transitions


def read_structure(file: h5py.File, path: str | os.PathLike) -> FileStructure:
    """Reads and checks everything but the finiteness of the transition arrays.

    Raises:
        MissingKeyError, UnsupportedFormatVersionError, SchemaError: see
        :mod:`data_tools.file_format.errors`.
    """
    metadata = DatasetMetadata.from_attrs(file.attrs, path)
    layout = _layout(file, metadata, path)
    num_transitions = len(file["observations"])
    num_episodes = len(_array(file, f"{EPISODES_GROUP}/start", path))
    _check_arrays(file, layout.transition_fields(), num_transitions, "transitions", path)
    _check_arrays(file, layout.episode_fields(), num_episodes, "episodes", path)
    for name, count in (("num_transitions", num_transitions), ("num_episodes", num_episodes)):
        if getattr(metadata, name) != count:
            _fail(path, f"attribute {name} = {getattr(metadata, name)} but {count} stored")
    episodes = _episode_table(file, layout, num_episodes, path)
    _fail_if(path, checks.boundary_problem(episodes.start, episodes.length, num_transitions))
    terminations, truncations = file["terminations"][()], file["truncations"][()]
    _fail_if(
        path,
        checks.done_flag_problem(terminations, truncations, episodes.start, episodes.length),
    )
    for stored_name, stored, reward_name in (
        ("return", episodes.returns, "team_rewards"),
        ("agent_returns", episodes.agent_returns, "rewards"),
    ):
        problem = checks.return_problem(
            f"{EPISODES_GROUP}/{stored_name}",
            stored,
            file[reward_name][()],
            episodes.start,
            reward_name,
        )
        _fail_if(path, problem)
    return FileStructure(metadata, layout, episodes)


def _layout(file: h5py.File, metadata: DatasetMetadata, path: str | os.PathLike) -> Layout:
    derived = metadata.states_are_observations
    arrays = (
        {"observations": 3, "actions": 3}
        if derived
        else {"observations": 3, "actions": 3, "states": 2}
    )
    shapes = {}
    for name, ndim in arrays.items():
        shapes[name] = _array(file, name, path).shape
        if len(shapes[name]) != ndim:
            _fail(path, f"{name} of shape {shapes[name]}, expected {ndim} dimensions")
    if derived and ("states" in file or f"{EPISODES_GROUP}/final_states" in file):
        _fail(path, "stored states although its attribute states_are_observations is 1")
    _, num_agents, obs_dim = shapes["observations"]
    if num_agents != len(metadata.agents):
        _fail(path, f"observations for {num_agents} agents but {len(metadata.agents)} agent names")
    group = file.get(ATTRIBUTES_GROUP, {})
    attribute_shapes = {
        name: _array(file, f"{ATTRIBUTES_GROUP}/{name}", path).shape[1:] for name in group
    }
    state_dim = num_agents * obs_dim if derived else shapes["states"][1]
    try:
        return Layout(
            num_agents, obs_dim, shapes["actions"][2], state_dim, attribute_shapes, derived
        )
    except ValueError as error:
        raise SchemaError(path, f"has {error} " + REGENERATE_HINT) from None


def _check_arrays(
    file: h5py.File,
    fields: dict[str, Field],
    rows: int,
    leading_axis: str,
    path: str | os.PathLike,
) -> None:
    for name, row_field in fields.items():
        array = _array(file, name, path)
        _fail_if(path, checks.shape_problem(name, array.shape, rows, row_field, leading_axis))
        _fail_if(path, checks.dtype_problem(name, array.dtype, row_field, exact=True))


def _episode_table(
    file: h5py.File, layout: Layout, num_episodes: int, path: str | os.PathLike
) -> EpisodeTable:
    group = file[EPISODES_GROUP]
    final_observations = group["final_observations"][()]
    if layout.states_are_observations:
        final_states = final_observations.reshape(num_episodes, layout.state_dim)
    else:
        final_states = group["final_states"][()]
    shift = {}
    if "shift" in group:
        for name, array in group["shift"].items():
            full_name = f"{SHIFT_GROUP}/{name}"
            if not isinstance(array, h5py.Dataset) or array.dtype.kind not in "biuf":
                _fail(path, f"{full_name} that is not an array of numbers")
            if array.shape[:1] != (num_episodes,):
                _fail(path, f"{full_name} of shape {array.shape}, expected ({num_episodes}, ...)")
            shift[name] = array[()]
    table = EpisodeTable(
        start=group["start"][()],
        length=group["length"][()],
        seed=group["seed"][()],
        returns=group["return"][()],
        agent_returns=group["agent_returns"][()],
        final_observations=final_observations,
        final_states=final_states,
        shift=shift,
    )
    for name in ("returns", "agent_returns", "final_observations", "final_states"):
        _fail_if(path, checks.finite_problem(f"{EPISODES_GROUP}/{name}", getattr(table, name)))
    _fail_if(path, checks.value_problem(f"{EPISODES_GROUP}/seed", table.seed))
    for name, values in shift.items():
        _fail_if(path, checks.finite_problem(f"{SHIFT_GROUP}/{name}", values))
    return table


def _array(file: h5py.File, name: str, path: str | os.PathLike) -> h5py.Dataset:
    array = file.get(name)
    if not isinstance(array, h5py.Dataset):
        raise MissingKeyError(path, f"has no array {name!r}. " + REGENERATE_HINT)
    return array


def _fail(path: str | os.PathLike, problem: str) -> None:
    raise SchemaError(path, f"has {problem}. " + REGENERATE_HINT)


def _fail_if(path: str | os.PathLike, problem: str | None) -> None:
    if problem is not None:
        _fail(path, problem)
