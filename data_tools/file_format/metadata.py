"""A dataset's file-level attributes: what was recorded, how, and the reference returns.

:class:`DatasetMetadata` converts to and from the HDF5 file attributes listed in
``docs/dataset-format.md``; mappings and lists are stored as JSON strings.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from data_tools.file_format.errors import (
    REGENERATE_HINT,
    MissingKeyError,
    SchemaError,
    UnsupportedFormatVersionError,
)
from data_tools.file_format.schema import (
    FORMAT_NAME,
    FORMAT_VERSION,
    QUALITIES,
    SUPPORTED_FORMAT_VERSIONS,
)

_JSON_ATTRIBUTES = ("env_kwargs", "behavior_policy", "agents")


@dataclass(frozen=True)
class DatasetMetadata:
    """The file attributes of one dataset.

    Attributes:
        env_id: the environment id the data comes from, e.g. ``"mcgd/Spread-v0"``.
        agents: the ``N`` agent names, in the order of the agent axis of every array.
        quality: one of :data:`data_tools.file_format.schema.QUALITIES`.
        behavior_policy: how the actions were chosen (name, algorithm, checkpoint
            fingerprint, noise, ...); free-form, JSON-serialisable.
        seed: the generation seed, ``-1`` if unknown.
        env_kwargs: keyword arguments the environment was built with (JSON-serialisable).
        ref_random_return: team return of a random policy, NaN if unknown.
        ref_expert_return: team return of an expert policy, NaN if unknown.
        created_by: the command line that wrote the file.
        package_version: version of the package that wrote the file.
        format_version: layout version, :data:`data_tools.file_format.schema.FORMAT_VERSION` when
        written. num_episodes: ``E``; 0 until the writer closes.
        num_transitions: ``T``; 0 until the writer closes.
        states_are_observations: states are not stored but are the concatenated observations
            (see :class:`data_tools.file_format.schema.Layout`); stored as the integer 0 or 1.
    """

    env_id: str
    agents: tuple[str, ...]
    quality: str
    behavior_policy: Mapping[str, Any]
    seed: int
    env_kwargs: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    ref_random_return: float = math.nan
    ref_expert_return: float = math.nan
    created_by: str = ""
    package_version: str = "unknown"
    format_version: int = FORMAT_VERSION
    num_episodes: int = 0
    num_transitions: int = 0
    states_are_observations: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.env_id, str) or not self.env_id:
            raise ValueError(f"env_id must be a non-empty string, got {self.env_id!r}.")
        if self.quality not in QUALITIES:
            raise ValueError(f"quality must be one of {QUALITIES}, got {self.quality!r}.")
        if not isinstance(self.agents, (list, tuple)) or not all(
            isinstance(name, str) for name in self.agents
        ):
            raise ValueError(f"agents must be a list of names (strings), got {self.agents!r}.")
        agents = tuple(self.agents)
        if not agents or len(set(agents)) != len(agents):
            raise ValueError(f"agents must be distinct names, at least one; got {list(agents)}.")
        object.__setattr__(self, "agents", agents)
        for name in ("created_by", "package_version"):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f"{name} must be a string, got {getattr(self, name)!r}.")
        for name in ("env_kwargs", "behavior_policy"):
            value = getattr(self, name)
            if not isinstance(value, Mapping):
                raise ValueError(f"{name} must be a mapping, got {type(value).__name__}.")
            object.__setattr__(self, name, MappingProxyType(dict(value)))
        for name in ("ref_random_return", "ref_expert_return"):
            value = getattr(self, name)
            if not _is_real(value) or math.isinf(value):
                raise ValueError(
                    f"{name} must be a finite number (NaN if unknown), got {_shown(value)}."
                )
            object.__setattr__(self, name, float(value))
        for name, least in (
            ("seed", -1),
            ("format_version", 1),
            ("num_episodes", 0),
            ("num_transitions", 0),
        ):
            self._set_int(name, least)
        flag = self.states_are_observations
        if not (_is_int(flag) or isinstance(flag, (bool, np.bool_))) or int(flag) not in (0, 1):
            raise ValueError(f"states_are_observations must be 0 or 1, got {flag!r}.")
        object.__setattr__(self, "states_are_observations", bool(self.states_are_observations))

    def _set_int(self, name: str, least: int) -> None:
        """Stores field ``name`` as an ``int`` if it is a whole number of at least ``least``
        (``-1`` for the seed: unknown); a float, bool or string is refused, not rounded."""
        value = getattr(self, name)
        if not _is_int(value) or int(value) < least:
            raise ValueError(f"{name} must be an integer of at least {least}, got {_shown(value)}.")
        object.__setattr__(self, name, int(value))

    def finished(
        self, num_episodes: int, num_transitions: int, states_are_observations: bool
    ) -> DatasetMetadata:
        """A copy with what is known once every episode is written."""
        return replace(
            self,
            num_episodes=int(num_episodes),
            num_transitions=int(num_transitions),
            states_are_observations=bool(states_are_observations),
        )

    def to_attrs(self) -> dict[str, Any]:
        """The HDF5 file attributes: ``format`` first, mappings and lists as JSON."""
        attrs: dict[str, Any] = {"format": FORMAT_NAME}
        for item in fields(self):
            value = getattr(self, item.name)
            if item.name in _JSON_ATTRIBUTES:
                value = _to_json(item.name, value)
            elif isinstance(value, bool):
                value = int(value)
            attrs[item.name] = value
        return attrs

    @classmethod
    def from_attrs(cls, attrs: Mapping[str, Any], path: str | os.PathLike) -> DatasetMetadata:
        """Parses file attributes, checking the format name and version first.

        Raises:
            MissingKeyError: an attribute is absent.
            UnsupportedFormatVersionError: ``format_version`` is not supported.
            SchemaError: the format name is another, or an attribute is malformed.
        """
        fmt = _required(attrs, "format", path)
        if fmt != FORMAT_NAME:
            raise SchemaError(
                path, f"has format {fmt!r}, not {FORMAT_NAME!r}: it is not an mcgd offline dataset."
            )
        version = _required(attrs, "format_version", path)
        if not _is_int(version) or int(version) not in SUPPORTED_FORMAT_VERSIONS:
            supported = ", ".join(map(str, SUPPORTED_FORMAT_VERSIONS))
            raise UnsupportedFormatVersionError(
                path,
                f"has format_version {version}; this reader supports {supported}. "
                + REGENERATE_HINT,
            )
        values = {}
        for item in fields(cls):
            value = _required(attrs, item.name, path)
            if item.name in _JSON_ATTRIBUTES:
                value = _from_json(item.name, value, path)
            values[item.name] = value
        try:
            return cls(**values)
        except (TypeError, ValueError) as error:
            raise SchemaError(path, f"has malformed attributes: {error}") from None


def _required(attrs: Mapping[str, Any], name: str, path: str | os.PathLike) -> Any:
    if name not in attrs:
        raise MissingKeyError(path, f"has no file attribute {name!r}. " + REGENERATE_HINT)
    value = attrs[name]
    return value.decode() if isinstance(value, bytes) else value


def _is_int(value: Any) -> bool:
    """A whole number that is not a bool (Python's or a numpy scalar, as HDF5 returns)."""
    if isinstance(value, (bool, np.bool_)):
        return False
    return isinstance(value, int) or (hasattr(value, "dtype") and value.dtype.kind in "iu")


def _shown(value: Any) -> str:
    """``value`` for a message: a numpy scalar as the Python value it holds."""
    return repr(value.item() if isinstance(value, np.generic) else value)


def _is_real(value: Any) -> bool:
    """A real number that is not a bool."""
    if isinstance(value, (bool, np.bool_)):
        return False
    return isinstance(value, (int, float)) or (
        hasattr(value, "dtype") and value.dtype.kind in "iuf"
    )


def _to_json(name: str, value: Any) -> str:
    plain = list(value) if name == "agents" else dict(value)
    try:
        return json.dumps(plain, sort_keys=True, allow_nan=True)
    except TypeError as error:
        raise ValueError(
            f"{name} must hold only JSON values (str, int, float, bool, None, lists, dicts): "
            f"{error}"
        ) from None


def _from_json(name: str, text: Any, path: str | os.PathLike) -> Any:
    try:
        return json.loads(text)
    except (TypeError, json.JSONDecodeError):
        raise SchemaError(path, f"has attribute {name!r} that is not valid JSON.") from None
