"""Command-line options generated from a config dataclass, one option per field, its help the
field's docstring (as CleanRL does), so that configs and CLIs never drift apart; and config
files: reading one, and checking that its values have the fields' types."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import json
import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

Config = TypeVar("Config")

_PARSERS = {"int": int, "float": float, "str": str}

_JSON_TYPES: dict[str, tuple[type, ...]] = {
    "int": (int,),
    "float": (int, float),
    "str": (str,),
    "bool": (bool,),
}
"""The values a JSON file may give a field of each type (``bool`` is no ``int`` here)."""
_ARTICLES = {"int": "an", "float": "a", "str": "a", "bool": "a"}


def field_docs(config_class: type) -> dict[str, str]:
    """Maps each field of ``config_class`` to the docstring written under it, in the class or in
    the dataclass it inherits the field from."""
    docs: dict[str, str] = {}
    for klass in reversed(config_class.__mro__):
        if dataclasses.is_dataclass(klass):
            docs.update(_docs_written_in(klass))
    return docs


def _docs_written_in(klass: type) -> dict[str, str]:
    """The field docstrings in the source of ``klass`` itself."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
    body = tree.body[0].body
    docs = {}
    for statement, following in zip(body, body[1:]):
        if (
            isinstance(statement, ast.AnnAssign)
            and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant)
        ):
            docs[statement.target.id] = " ".join(str(following.value.value).split())
    return docs


def add_config_arguments(
    parser: argparse.ArgumentParser,
    config_class: type,
    skip: tuple[str, ...] = (),
    default_notes: Mapping[str, str] | None = None,
) -> None:
    """Adds ``--field-name`` for every field of ``config_class`` not in ``skip``.

    Args:
        parser: where the options go.
        config_class: a dataclass whose fields carry docstrings.
        skip: fields to leave out (e.g. added already from another config).
        default_notes: what the help says in brackets instead of ``default: <value>``, per field
            (e.g. the defaults of several configs sharing the option).
    """
    docs = field_docs(config_class)
    notes = default_notes or {}
    for field in dataclasses.fields(config_class):
        if field.name in skip:
            continue
        flag = "--" + field.name.replace("_", "-")
        note = notes.get(field.name, f"default: {field.default}")
        help_text = f"{docs.get(field.name, '')} ({note})"
        if field.type == "bool":
            parser.add_argument(
                flag, action=argparse.BooleanOptionalAction, default=None, help=help_text
            )
        else:
            parser.add_argument(
                flag,
                type=_PARSERS[field.type],
                default=None,
                help=help_text,
                metavar=field.type.upper(),
            )


def config_from_arguments(base: Config, args: argparse.Namespace, **fixed: Any) -> Config:
    """``base`` with every option the user gave (not ``None``) and ``fixed`` applied."""
    given = {
        field.name: getattr(args, field.name)
        for field in dataclasses.fields(base)
        if getattr(args, field.name, None) is not None
    }
    return dataclasses.replace(base, **{**given, **fixed})


def check_field_types(values: Mapping[str, Any], source: str, *config_classes: type) -> None:
    """Raises ``ValueError`` naming every value of ``values`` (read from ``source``, e.g. a
    JSON file) whose type is not that of its field in ``config_classes``.

    For ``{"steps": "ten"}`` and ``source="config file 'run.json'"`` the message is ``config file
    'run.json': steps must be an int, got 'ten' (str); fix the file.``
    """
    types = {
        field.name: field.type for config in config_classes for field in dataclasses.fields(config)
    }
    wrong = [
        f"{name} must be {_ARTICLES[types[name]]} {types[name]}, got {value!r} "
        f"({type(value).__name__})"
        for name, value in values.items()
        if name in types
        and not (
            isinstance(value, _JSON_TYPES[types[name]])
            and (types[name] == "bool" or not isinstance(value, bool))
        )
    ]
    if wrong:
        raise ValueError(f"{source}: {'; '.join(wrong)}; fix the file.")


def read_config_file(path: str | Path) -> dict[str, Any]:
    """The JSON object of config fields in ``path``, e.g. a run's ``config.json`` (a flat
    object; non-field keys such as ``algo`` are for callers to remove).

    Raises:
        FileNotFoundError: no file at ``path``.
        ValueError: the file is not a JSON object.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file '{path}' does not exist.")
    try:
        values = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"config file '{path}' is not valid JSON: {error}.") from None
    if not isinstance(values, dict):
        raise ValueError(f"config file '{path}' must hold a JSON object of config fields.")
    return values
