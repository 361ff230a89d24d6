"""The suite's installed version, recorded in datasets, evaluation results and reports."""

from __future__ import annotations

import importlib.metadata

PACKAGE = "mcgd-suite"
"""The distribution name (``pip install mcgd-suite``)."""


def install_line(extra: str) -> str:
    """How to add the optional dependencies ``extra`` (``"ray"``, ``"minari"`` ...): from the
    suite's checkout, as the package is installed (it is not on PyPI)."""
    return f"pip install -e '.[{extra}]' in the {PACKAGE} checkout"


def package_version() -> str:
    """The installed version of :data:`PACKAGE`, or ``"unknown (not installed)"`` when the code
    runs from a source tree that was never installed."""
    try:
        return importlib.metadata.version(PACKAGE)
    except importlib.metadata.PackageNotFoundError:
        return "unknown (not installed)"
