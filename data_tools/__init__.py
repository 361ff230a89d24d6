"""Offline datasets: the HDF5 format, generation from behaviour policies, and loading.

>>> import data_tools
>>> dataset = data_tools.load("spread-expert.h5", env_id="mcgd/Spread-v0")  # doctest: +SKIP
>>> report = data_tools.validate("spread-expert.h5")  # doctest: +SKIP

The format is specified in ``docs/dataset-format.md``; :class:`DatasetWriter` writes it.
"""

from data_tools.exchange.omar import import_omar
from data_tools.file_format.errors import (
    CorruptDatasetError,
    DatasetError,
    EnvMismatchError,
    ExternalDataError,
    MissingKeyError,
    SchemaError,
    UnsupportedFormatVersionError,
)
from data_tools.file_format.writer import DatasetWriter, write_dataset
from data_tools.loading.dataset import OfflineDataset, load
from data_tools.loading.validation import ValidationReport, validate
from mcgd_envs.package_version import package_version as _package_version

__version__ = _package_version()
"""The installed mcgd-suite version (the three packages share it)."""

__all__ = [
    "CorruptDatasetError",
    "DatasetError",
    "DatasetWriter",
    "EnvMismatchError",
    "ExternalDataError",
    "MissingKeyError",
    "OfflineDataset",
    "SchemaError",
    "UnsupportedFormatVersionError",
    "ValidationReport",
    "import_omar",
    "load",
    "validate",
    "write_dataset",
]
