"""The one strict loader behind the project's YAML configs (perception, robot, cell, camera).

A config is a tree of frozen dataclasses whose fields carry their allowed range and a
description (:func:`bounded`); the YAML file holds every value (a field with a default in code
is not read from the file: it is filled in by the loader, like the folder a file came from).
Values are booleans, numbers, non-empty strings, or tuples of them (fixed length, or
``tuple[float, ...]``); a range applies to every number of a tuple. :func:`build_section` turns
a decoded YAML mapping into such a tree and refuses, in one line naming the dotted key, anything
unknown, missing, of the wrong type or out of range.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import field
from pathlib import Path
from typing import Any, TypeVar

import yaml

from app.errors import ConfigError

T = TypeVar("T")


def bounded(lo: float, hi: float, doc: str) -> Any:
    """A required config field with an allowed closed range [lo, hi] and a description."""
    return field(metadata={"range": (lo, hi), "doc": doc})


def read_yaml(path: Path, error: type[ConfigError] = ConfigError, what: str = "config") -> Any:
    """The decoded YAML document at ``path``, or ``error`` with a one-line reason."""
    if not path.is_file():
        raise error(f"{path}: {what} file not found")
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise error(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from exc


def build_section(cls: type[T], data: Any, where: str, error: type[ConfigError] = ConfigError) -> T:
    """Dataclass ``cls`` from a mapping, checking keys, types and ranges (``None`` is empty)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise error(f"{where}: expected a mapping, got {type(data).__name__}")
    known = {f.name: f for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING}
    unknown = sorted(str(k) for k in set(data) - set(known))
    if unknown:
        raise error(f"{where}: unknown key(s) {', '.join(unknown)}")
    missing = sorted(set(known) - set(data))
    if missing:
        raise error(f"{where}: missing key(s) {', '.join(missing)}")
    hints = typing.get_type_hints(cls)
    values: dict[str, Any] = {}
    for name, f in known.items():
        key = f"{where}.{name}"
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            values[name] = build_section(hint, data[name], key, error)
        else:
            values[name] = _scalar(data[name], hint, key, f.metadata.get("range"), error)
    return cls(**values)


def _scalar(
    value: Any,
    hint: Any,
    key: str,
    bounds: tuple[float, float] | None,
    error: type[ConfigError],
) -> Any:
    if typing.get_origin(hint) is tuple:
        return _tuple(value, typing.get_args(hint), key, bounds, error)
    if isinstance(hint, types.UnionType):
        hint = next(a for a in typing.get_args(hint) if a is not type(None))
    if hint is bool:
        if not isinstance(value, bool):
            raise error(f"{key}: expected true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str) or not value:
            raise error(f"{key}: expected a non-empty string, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise error(f"{key}: expected an integer, got {value!r}")
    elif isinstance(value, bool) or not isinstance(value, int | float):
        raise error(f"{key}: expected a number, got {value!r}")
    else:
        value = float(value)
    if bounds is not None and not bounds[0] <= value <= bounds[1]:
        raise error(f"{key}: {value} is outside the allowed range [{bounds[0]}, {bounds[1]}]")
    return value


def _tuple(
    value: Any,
    args: tuple[Any, ...],
    key: str,
    bounds: tuple[float, float] | None,
    error: type[ConfigError],
) -> tuple[Any, ...]:
    if not isinstance(value, list):
        raise error(f"{key}: expected a list, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        if not value:
            raise error(f"{key}: expected at least one value")
        hints = [args[0]] * len(value)
    elif len(value) != len(args):
        raise error(f"{key}: expected {len(args)} values, got {len(value)}")
    else:
        hints = list(args)
    return tuple(
        _scalar(v, h, f"{key}[{i}]", bounds, error)
        for i, (h, v) in enumerate(zip(hints, value, strict=True))
    )
