"""Option types that check a value as ``argparse`` parses it, so that a missing input, an
output that cannot be written or a count below its minimum is one error line before any work
starts.

Each is an option's ``type``: it returns the value (a path unchanged), or raises
``argparse.ArgumentTypeError`` saying what is wrong and what to do. The messages say
``{option}`` where the option's name goes; the ``mcgd`` command fills it in and prints one line,
e.g. ``mcgd eval: error: --episodes must be at least 1, got 0.``

- :func:`positive_int`, :func:`non_negative_int`: counts and seeds; :func:`thread_count`;
- :func:`finite_float`, :func:`non_negative_float`: numbers, never inf or NaN;

- :func:`input_file`: an existing, readable file (not a folder);
- :func:`input_dir`: an existing folder;
- :func:`output_file`: not a folder, in an existing folder that can be written;
- :func:`image_file`: an :func:`output_file` whose suffix names a picture format;
- :func:`output_dir`: not a file; created with its parents, so the nearest existing folder
  above it can be written.

A command whose named outputs must not replace existing files adds ``--overwrite`` with
:func:`add_overwrite_option`; the ``mcgd`` command refuses such an output that exists before the
command starts (:func:`check_new_outputs`).

>>> parser = argparse.ArgumentParser()
>>> _ = parser.add_argument("--json", type=output_file)
>>> parser.parse_args(["--json", "scores.json"]).json
'scores.json'
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from data_tools.common.config_checks import MAX_THREADS


def positive_int(text: str) -> int:
    """``text`` as an int of at least 1 (episodes, worlds, steps)."""
    return _int_at_least(text, 1)


def non_negative_int(text: str) -> int:
    """``text`` as an int of at least 0 (seeds, optional counts)."""
    return _int_at_least(text, 0)


def finite_float(text: str) -> float:
    """``text`` as a finite float (not inf or NaN)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{{option}} {text!r} is not a number.") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{{option}} must be a finite number, got {text!r}.")
    return value


def non_negative_float(text: str) -> float:
    """``text`` as a finite float of at least 0."""
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{{option}} must be 0 or more, got {value:g}.")
    return value


def severity_list(text: str) -> list[float]:
    """``text``, a comma list of severities, as floats of at least 0 in increasing order."""
    values = [non_negative_float(part.strip()) for part in text.split(",") if part.strip()]
    if not values or any(later <= earlier for earlier, later in zip(values, values[1:])):
        raise argparse.ArgumentTypeError(
            f"{{option}} must be increasing severities >= 0, e.g. 0,0.5,1,2; got {text!r}."
        )
    return values


def json_object(
    text: str,
    option: str = "{option}",
    entries: str = "option -> value",
    example: str = '{"severity": 2}',
    entries_valid: Callable[[dict], bool] = lambda value: True,
) -> dict:
    """``text`` as the JSON object of ``option`` (the option's name where it is given to
    ``argparse``), whose entries are ``entries`` as in ``example``.

    Raises:
        argparse.ArgumentTypeError: not JSON, not an object, or ``entries_valid`` refuses it.
    """
    import json

    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"{option} is not JSON ({error}).") from None
    if not isinstance(value, dict) or not entries_valid(value):
        raise argparse.ArgumentTypeError(
            f"{option} must be a JSON object of {entries}, e.g. '{example}'; got {text!r}."
        )
    return value


def thread_count(text: str) -> int:
    """``text`` as a number of torch CPU threads: 1 to
    :data:`~data_tools.common.config_checks.MAX_THREADS`."""
    value = _int_at_least(text, 1)
    if value > MAX_THREADS:
        raise argparse.ArgumentTypeError(f"{{option}} must be at most {MAX_THREADS}, got {value}.")
    return value


def _int_at_least(text: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{{option}} {text!r} is not an integer.") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{{option}} must be at least {minimum}, got {value}.")
    return value


def input_file(text: str) -> str:
    """``text`` if it names an existing, readable file."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{{option}} '{text}' is a folder; pass a file.")
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{{option}} '{text}' does not exist; check the path.")
    if not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(
            f"{{option}} '{text}' cannot be read; check its permissions."
        )
    return text


def input_dir(text: str) -> str:
    """``text`` if it names an existing folder."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{{option}} '{text}' is a file; pass a folder.")
    if not path.is_dir():
        raise argparse.ArgumentTypeError(
            f"{{option}} '{text}' does not exist; pass an existing folder."
        )
    return text


def output_file(text: str) -> str:
    """``text`` if it is not a folder and its folder exists and can be written."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{{option}} '{text}' is a folder; name a file to write.")
    folder = path.parent
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(
            f"the folder of {{option}} '{text}' does not exist; create '{folder}' or write "
            "elsewhere."
        )
    _require_writable(folder, text)
    return text


IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp")
"""The picture formats matplotlib writes, by file suffix."""


def image_file(text: str) -> str:
    """``text`` if it is an :func:`output_file` ending in one of :data:`IMAGE_SUFFIXES`."""
    output_file(text)
    if Path(text).suffix.lower() not in IMAGE_SUFFIXES:
        raise argparse.ArgumentTypeError(
            f"{{option}} '{text}' is no picture file; end it in one of "
            f"{', '.join(IMAGE_SUFFIXES)} (e.g. scores.png)."
        )
    return text


def add_overwrite_option(parser: argparse.ArgumentParser, *outputs: str) -> None:
    """Adds ``--overwrite`` to ``parser``: without it, the files its options ``outputs`` (their
    ``dest`` names) name must not exist (:func:`check_new_outputs`)."""
    parser.add_argument(
        "--overwrite", action="store_true", help="replace output files that exist already"
    )
    parser.set_defaults(new_outputs=outputs)


def check_new_outputs(args: argparse.Namespace) -> None:
    """Refuses, before a command's work, a named output that exists where ``--overwrite`` is
    absent (see :func:`add_overwrite_option`).

    Raises:
        TargetExistsError: the first such file (an ``OSError`` that the ``mcgd`` command prints
            as one line).
    """
    from data_tools.common.atomic import check_target

    for output in getattr(args, "new_outputs", ()):
        path = getattr(args, output, None)
        if path:
            check_target(path, overwrite=args.overwrite)


def output_dir(text: str) -> str:
    """``text`` if it is a folder, or can be created as one, that can be written."""
    path = Path(text).absolute()
    existing = next(folder for folder in (path, *path.parents) if folder.exists())
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(
            f"{{option}} '{text}' cannot be made: '{existing}' is a file; write elsewhere."
        )
    _require_writable(existing, text)
    return text


def _require_writable(folder: Path, text: str) -> None:
    """Creates and removes a temporary file in ``folder`` (permission bits do not tell for
    root, or on read-only file systems)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as error:
        raise argparse.ArgumentTypeError(
            f"{{option}} '{text}' cannot be written: '{folder}' is not writable "
            f"({error.strerror}); write elsewhere."
        ) from None
