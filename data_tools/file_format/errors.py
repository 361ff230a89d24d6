"""The errors raised for bad dataset files and bad data, each naming the file and the problem.

Every error is a :class:`DatasetError`, itself a ``ValueError``, so the ``mcgd`` command prints it
as one line. The message reads ``'<file>' <problem>. <what to do>``:

>>> str(MissingKeyError("spread.h5", "has no dataset 'observations'. Regenerate it."))
"'spread.h5' has no dataset 'observations'. Regenerate it."
"""

from __future__ import annotations

import os

REGENERATE_HINT = "Regenerate it with 'mcgd data generate' or 'mcgd data import-omar'."


class DatasetError(ValueError):
    """A dataset file, or data bound for one, is unusable.

    Attributes:
        path: the file (or folder) concerned, as the caller gave it.
        problem: what is wrong, phrased to follow the quoted file name.
    """

    def __init__(self, path: str | os.PathLike, problem: str) -> None:
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(f"'{self.path}' {problem}")


class CorruptDatasetError(DatasetError):
    """The file is not HDF5, is truncated, or a part of it cannot be read."""


class MissingKeyError(DatasetError):
    """A required dataset, group or attribute is absent."""


class UnsupportedFormatVersionError(DatasetError):
    """The file's ``format_version`` is one this reader does not support."""


class EnvMismatchError(DatasetError):
    """The file holds data of another environment than the one expected."""


class ExternalDataError(DatasetError):
    """A member of the file is stored outside it: an external link, a virtual dataset or raw
    external storage. The suite reads only what a file holds itself."""


class SchemaError(DatasetError):
    """Wrong shapes or dtypes, inconsistent episode boundaries, or non-finite values."""
