"""Checking a whole dataset file, chunk by chunk, without holding it in memory.

:func:`validate` runs every check of the format: format name and version, attributes, array
names, shapes and dtypes, ``T`` and ``E`` consistency, contiguous episodes covering ``T``, done
flags exactly at episode ends, returns equal to the sums of rewards, finite values in every
array, and the fit to the environment the file names (a registered id; its agent count and its
observation, action and state sizes: :mod:`data_tools.loading.env_fit`). It reads every chunk, so a
damaged chunk is found too.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from data_tools.file_format import checks
from data_tools.file_format.errors import REGENERATE_HINT, SchemaError
from data_tools.file_format.schema import ATTRIBUTES_GROUP
from data_tools.loading.dataset import STORED_KEYS, load

VALIDATION_CHUNK = 1 << 16
"""Transitions read at once."""


@dataclass(frozen=True)
class ValidationReport:
    """What :func:`validate` checked.

    Attributes:
        path: the file.
        env_id, quality: from the file attributes.
        format_version: the layout version.
        num_transitions, num_episodes: ``T`` and ``E``.
        file_bytes: size on disk.
        arrays: the transition arrays whose every value was read and found finite.
    """

    path: str
    env_id: str
    quality: str
    format_version: int
    num_transitions: int
    num_episodes: int
    file_bytes: int
    arrays: tuple[str, ...]

    def summary(self) -> str:
        """One line: env, quality, sizes, format version."""
        return (
            f"{self.env_id}, {self.quality}: {self.num_transitions:,} transitions in "
            f"{self.num_episodes:,} episodes, {self.file_bytes / 1e6:.1f} MB, "
            f"format v{self.format_version}"
        )


def validate(path: str | os.PathLike, *, env_id: str | None = None) -> ValidationReport:
    """Checks everything in the file at ``path``.

    Args:
        path: the ``.h5`` file.
        env_id: if given, the environment id the file must hold.

    Raises:
        FileNotFoundError: no file at ``path``.
        DatasetError: the first problem found, as one of its kinds (``CorruptDatasetError``,
            ``MissingKeyError``, ``UnsupportedFormatVersionError``, ``EnvMismatchError``,
            ``SchemaError``: see :mod:`data_tools.file_format.errors`).
    """
    with load(path, in_memory=False, env_id=env_id) as dataset:
        keys = (*STORED_KEYS, "attributes")
        for first, chunk in zip(
            range(0, len(dataset), VALIDATION_CHUNK), dataset.iter_chunks(VALIDATION_CHUNK, keys)
        ):
            attributes = chunk.pop("attributes")
            chunk.update(
                {f"{ATTRIBUTES_GROUP}/{name}": value for name, value in attributes.items()}
            )
            for name, values in chunk.items():
                problem = checks.value_problem(name, values, row_offset=first)
                if problem is not None:
                    raise SchemaError(path, f"has {problem}. " + REGENERATE_HINT)
        return ValidationReport(
            path=os.fspath(path),
            env_id=dataset.env_id,
            quality=dataset.quality,
            format_version=dataset.format_version,
            num_transitions=dataset.num_transitions,
            num_episodes=dataset.num_episodes,
            file_bytes=os.path.getsize(path),
            arrays=tuple(dataset.layout.transition_fields()),
        )
