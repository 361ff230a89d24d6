"""The HDF5 layout of an offline dataset: names, per-row shapes and dtypes, and storage filters.

``docs/dataset-format.md`` is the specification; this module is its single source in code. The
writer builds files from it, and the validator and loader check files against it. ``T`` is the
number of transitions, ``E`` of episodes, ``N`` of agents.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

FORMAT_NAME = "mcgd-offline-marl"
FORMAT_VERSION = 2
SUPPORTED_FORMAT_VERSIONS: tuple[int, ...] = (1, 2)

QUALITIES: tuple[str, ...] = ("random", "medium-replay", "medium", "expert", "poor", "good")

ATTRIBUTES_GROUP = "attributes"
EPISODES_GROUP = "episodes"
SHIFT_GROUP = "episodes/shift"

CHUNK_BYTES = 1 << 20
"""Most uncompressed bytes in one chunk (HDF5's default chunk cache holds one such chunk)."""
MAX_CHUNK_ROWS = 1 << 16
"""Most rows (transitions or episodes) in one chunk."""
COMPRESSIONS: tuple[str, ...] = ("gzip", "lzf", "none")
GZIP_LEVEL = 4


class Field(NamedTuple):
    """One stored array: the shape of one row (one transition or one episode), its dtype, and
    the names of the row's axes (for messages and documentation)."""

    row_shape: tuple[int, ...]
    dtype: np.dtype
    axes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Layout:
    """The sizes that fix every array's row shape.

    Attributes:
        num_agents: ``N``.
        obs_dim: per-agent observation size.
        act_dim: per-agent action size.
        state_dim: global state size.
        attribute_shapes: attribute name -> per-step shape, ``(N,)`` for per-agent attributes,
            ``(N, act_dim)`` for per-joint ones (format version 2)
            (speed, power) or ``()`` for world ones (density, friction).
        states_are_observations: the state is the agents' observations laid end to end
            (``state_dim = N * obs_dim``, the MPE convention), so ``states`` and
            ``episodes/final_states`` are not stored but read from the observations.
    """

    num_agents: int
    obs_dim: int
    act_dim: int
    state_dim: int
    attribute_shapes: Mapping[str, tuple[int, ...]] = field(
        default_factory=lambda: MappingProxyType({})
    )
    states_are_observations: bool = False

    def __post_init__(self) -> None:
        for name, shape in self.attribute_shapes.items():
            if tuple(shape) not in ((), (self.num_agents,), (self.num_agents, self.act_dim)):
                raise ValueError(
                    f"attribute {name!r} has per-step shape {tuple(shape)}; use () for a world "
                    f"attribute, ({self.num_agents},) for a per-agent one or "
                    f"({self.num_agents}, {self.act_dim}) for a per-joint one."
                )
        for name in ("num_agents", "obs_dim", "act_dim", "state_dim"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}.")
        if self.states_are_observations and self.state_dim != self.num_agents * self.obs_dim:
            raise ValueError(
                f"state_dim {self.state_dim} is not num_agents * obs_dim = "
                f"{self.num_agents * self.obs_dim}, so states cannot be the observations."
            )
        shapes = {name: tuple(shape) for name, shape in sorted(self.attribute_shapes.items())}
        object.__setattr__(self, "attribute_shapes", MappingProxyType(shapes))

    def with_states_from_observations(self, derived: bool) -> Layout:
        """A copy with :attr:`states_are_observations` set to ``derived``."""
        return replace(self, states_are_observations=bool(derived))

    def transition_fields(self) -> dict[str, Field]:
        """Path -> field of every stored per-transition array (leading dim ``T``)."""
        n, f32, flag = self.num_agents, np.dtype(np.float32), np.dtype(bool)
        fields = {
            "observations": Field((n, self.obs_dim), f32, ("agents", "obs_dim")),
            "actions": Field((n, self.act_dim), f32, ("agents", "act_dim")),
            "rewards": Field((n,), f32, ("agents",)),
            "team_rewards": Field((), f32),
            "terminations": Field((), flag),
            "truncations": Field((), flag),
            "states": Field((self.state_dim,), f32, ("state_dim",)),
        }
        if self.states_are_observations:
            del fields["states"]
        for name, shape in self.attribute_shapes.items():
            dims = ("agents", "act_dim")[: len(shape)]
            fields[f"{ATTRIBUTES_GROUP}/{name}"] = Field(shape, f32, dims)
        return fields

    def episode_fields(self) -> dict[str, Field]:
        """Path -> field of every stored per-episode array (leading dim ``E``), shift arrays
        excluded."""
        n, i64, f64 = self.num_agents, np.dtype(np.int64), np.dtype(np.float64)
        f32 = np.dtype(np.float32)
        fields = {
            f"{EPISODES_GROUP}/start": Field((), i64),
            f"{EPISODES_GROUP}/length": Field((), i64),
            f"{EPISODES_GROUP}/seed": Field((), i64),
            f"{EPISODES_GROUP}/return": Field((), f64),
            f"{EPISODES_GROUP}/agent_returns": Field((n,), f64, ("agents",)),
            f"{EPISODES_GROUP}/final_observations": Field(
                (n, self.obs_dim), f32, ("agents", "obs_dim")
            ),
            f"{EPISODES_GROUP}/final_states": Field((self.state_dim,), f32, ("state_dim",)),
        }
        if self.states_are_observations:
            del fields[f"{EPISODES_GROUP}/final_states"]
        return fields


def chunk_rows(row_shape: tuple[int, ...], dtype: np.dtype, rows_available: int) -> int:
    """Rows per chunk: the largest power of two with at most :data:`CHUNK_BYTES` per chunk,
    at most :data:`MAX_CHUNK_ROWS`, clipped to ``rows_available`` (at least 1).

    >>> chunk_rows((3, 18), np.float32, 1_000_000)  # Spread observations: 216 bytes a row
    4096
    >>> chunk_rows((), np.bool_, 1_000_000), chunk_rows((3, 18), np.float32, 300)
    (65536, 300)
    """
    row_bytes = int(np.prod(row_shape, dtype=np.int64)) * np.dtype(dtype).itemsize
    rows = 1 << max(0, (CHUNK_BYTES // max(row_bytes, 1)).bit_length() - 1)
    return max(1, min(rows, MAX_CHUNK_ROWS, rows_available))


def storage_options(
    row_shape: tuple[int, ...], dtype: np.dtype, rows_available: int, compression: str
) -> dict[str, Any]:
    """Keyword arguments for ``h5py.Group.create_dataset`` of a resizable array along rows."""
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression must be one of {COMPRESSIONS}, got {compression!r}.")
    options: dict[str, Any] = {
        "shape": (0, *row_shape),
        "maxshape": (None, *row_shape),
        "dtype": dtype,
        "chunks": (chunk_rows(row_shape, dtype, rows_available), *row_shape),
    }
    if compression == "gzip":
        options.update(compression="gzip", compression_opts=GZIP_LEVEL, shuffle=True)
    elif compression == "lzf":
        options.update(compression="lzf", shuffle=True)
    return options
