"""Frozen dataclasses ↔ TOML, with one validation path for files, overrides and the API.

Unknown keys are refused with the closest known key suggested; values are
coerced only where TOML cannot express the type (lists → tuples).  Field
validation itself stays in each dataclass's ``__post_init__``.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from snake_bullet.errors import ConfigError, expected

T = TypeVar("T")


def load_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Parse a TOML file; missing or malformed files raise :class:`ConfigError`."""
    source = Path(path)
    if not source.is_file():
        raise ConfigError(f"config file {str(source)!r} does not exist")
    try:
        return tomllib.loads(source.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {str(source)!r} is not valid TOML: {exc}") from None


def _suggest(key: str, known: list[str]) -> str:
    close = difflib.get_close_matches(key, known, n=1)
    return f"; did you mean {close[0]!r}?" if close else f"; known keys: {', '.join(known)}"


def _tuple(values: Any, args: tuple[Any, ...]) -> tuple[Any, ...]:
    """Lists become tuples; ints in float slots become floats, so equal configs hash equal."""
    kinds = [args[0]] * len(values) if len(args) == 2 and args[1] is Ellipsis else list(args)
    return tuple(
        float(v) if k is float and isinstance(v, int) and not isinstance(v, bool) else v
        for v, k in zip(values, kinds + [None] * len(values), strict=False)
    )


def _coerce(value: Any, hint: Any, where: str) -> Any:
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if isinstance(value, hint):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(expected(where, "a table", value))
        return from_mapping(hint, value, where)
    if origin is tuple and isinstance(value, list | tuple):
        return _tuple(value, typing.get_args(hint))
    if origin in (types.UnionType, typing.Union):
        for option in typing.get_args(hint):
            if typing.get_origin(option) is tuple and isinstance(value, list | tuple):
                return _tuple(value, typing.get_args(option))
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def from_mapping(cls: type[T], data: Mapping[str, Any], where: str = "") -> T:
    """Build dataclass ``cls`` from a (nested) mapping, refusing unknown keys."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    kwargs = {}
    for key, value in data.items():
        path = f"{where}.{key}" if where else key
        if key not in hints or key not in names:
            raise ConfigError(f"unknown config key {path!r}" + _suggest(key, names))
        kwargs[key] = _coerce(value, hints[key], path)
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"{where or cls.__name__}: {exc}") from None


def to_mapping(obj: Any) -> dict[str, Any]:
    """Plain dict (tuples → lists, ``None`` dropped) suitable for TOML."""
    out: dict[str, Any] = {}
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if dataclasses.is_dataclass(value):
            out[field.name] = to_mapping(value)
        elif isinstance(value, tuple):
            out[field.name] = list(value)
        elif value is not None:
            out[field.name] = value
    return out


def with_overrides(obj: T, overrides: Mapping[str, Any]) -> T:
    """Copy with dotted keys replaced (``{"robot.units": 5}``); ``None`` means keep."""
    data = to_mapping(obj)
    for dotted, value in overrides.items():
        if value is None:
            continue
        node = data
        *parents, leaf = dotted.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return from_mapping(type(obj), data)
