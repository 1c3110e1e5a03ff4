"""Typed, frozen parameter objects from plain dicts (TOML at the edge), with errors for people.

Every section of a scenario is a frozen dataclass. :func:`from_dict` builds one from a mapping,
refusing unknown keys (naming the key, the section and the file). Types are checked by
:func:`check_fields`, which every section's ``__post_init__`` calls first (numbers finite,
whole where an int is due, strings, booleans, nested sections), and the range checks follow it
there, so code and files share one validation.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import types
import typing
from typing import Any

__all__ = ["ConfigError", "from_dict", "to_dict", "check", "check_fields", "suggest"]


class ConfigError(ValueError):
    """Invalid configuration. The message is one line, fit to show a user as it is."""


def suggest(word: str, options) -> str:
    """' (did you mean X?)' for the closest option, or ''."""
    import difflib
    close = difflib.get_close_matches(word, list(options), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def check(condition: bool, key: str, message: str) -> None:
    """Raise a :class:`ConfigError` about ``key`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(f"{key}: {message}")


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_number(value) -> bool:
    """A real number that is not a bool (numpy scalars included)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, _np_bool()))


def _np_bool():
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a dependency
        return bool
    return np.bool_


def _describe(value) -> str:
    """``value`` for a message: its repr, shortened, and its type when that is not obvious."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    if isinstance(value, (dict, list, tuple, set)) or not isinstance(
            value, (str, int, float, bool, type(None))):
        text = f"a {type(value).__name__} ({text})"
    return text


def _coerce(value: Any, hint: Any, key: str, tables: bool = True) -> Any:
    """``value`` checked against the type ``hint`` and normalised (a whole float for an int
    field, an int for a float field, a list for a tuple); a :class:`ConfigError` naming
    ``key`` otherwise. Floats must be finite. With ``tables`` a nested dataclass may be given
    as a mapping (a TOML table), otherwise it must be an instance."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], key, tables)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {_describe(value)}")
        args = typing.get_args(hint)
        item = args[0]
        if len(args) != 2 or args[1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(v, item, f"{key}[{i}]", tables) for i, v in enumerate(value))
    if hint is bool:
        if not isinstance(value, (bool, _np_bool())):
            raise ConfigError(f"{key}: expected true or false, got {_describe(value)}")
        return bool(value)
    if hint is int:
        if isinstance(value, numbers.Integral) and not isinstance(value, (bool, _np_bool())):
            return int(value)
        if _is_number(value) and math.isfinite(value) and float(value).is_integer():
            return int(value)
        raise ConfigError(f"{key}: expected a whole number, got {_describe(value)}")
    if hint is float:
        if not _is_number(value):
            raise ConfigError(f"{key}: expected a number, got {_describe(value)}")
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            raise ConfigError(f"{key}: expected a finite number, got {_describe(value)}")
        return number
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {_describe(value)}")
        return value
    if dataclasses.is_dataclass(hint):
        if isinstance(value, hint):
            return value
        if tables and isinstance(value, dict):
            return from_dict(hint, value, key)
        if tables:
            raise ConfigError(f"{key} must be a table ([{key}] followed by its keys), got "
                              f"{_describe(value)}")
        raise ConfigError(f"{key}: expected a {hint.__name__} (e.g. {hint.__name__}(...)), "
                          f"got {_describe(value)}")
    return value


@functools.cache
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def check_fields(obj, section: str = "") -> None:
    """Check every field of the frozen dataclass ``obj`` against its type hint, the same
    check :func:`from_dict` applies to a file: numbers where numbers are due (finite, whole
    where an int is), strings, booleans, sections as their dataclasses. Values are normalised
    in place (``5.0`` -> ``5`` for an int field, ``[1, 2]`` -> ``(1.0, 2.0)``). Called first in
    every section's ``__post_init__``, so that code and files share one validation; range
    checks follow it there.

    Raises a :class:`ConfigError` naming ``section.field``."""
    hints = _hints(type(obj))
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{section}.{f.name}" if section else f.name
        normal = _coerce(value, hints[f.name], key, tables=False)
        if normal is not value:
            object.__setattr__(obj, f.name, normal)


def from_dict(cls, data: dict, section: str = "", source: str | None = None,
              root: str = ""):
    """Build the frozen dataclass ``cls`` from ``data``.

    Parameters
    ----------
    cls : dataclass type
    data : mapping of field name to value (nested dataclasses as nested mappings)
    section : the dotted name of this section, for messages
    source : the file the mapping came from, for messages
    root : the name of the table that plain (non-table) keys came from, when ``section`` is ""
    """
    where = f" in {source}" if source else ""
    hints = _hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}

    def dotted_name(key):
        if section:
            return f"{section}.{key}"
        table = isinstance(data.get(key), dict) or dataclasses.is_dataclass(hints.get(key))
        return f"{root}.{key}" if root and not table else key

    for key in data:
        if key not in names:
            dotted = dotted_name(key)
            raise ConfigError(f"unknown key {dotted!r}{where}{suggest(key, names)}")
    kwargs = {}
    try:
        for key, value in data.items():
            dotted = dotted_name(key)
            kwargs[key] = _coerce(value, hints[key], dotted)
        return cls(**kwargs)
    except ConfigError as exc:
        if source and source not in str(exc):
            raise ConfigError(f"{exc}{where}") from None
        raise
    except ValueError as exc:  # a range check in __post_init__
        raise ConfigError(f"{exc}{where}") from None


def to_dict(obj) -> dict:
    """The inverse of :func:`from_dict`: nested plain dicts, None values dropped (TOML has no null)."""
    out = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None:
            continue
        if dataclasses.is_dataclass(value):
            value = to_dict(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[f.name] = value
    return out
