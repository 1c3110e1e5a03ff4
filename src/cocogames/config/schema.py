"""Typed, frozen parameter objects from plain dicts (TOML at the edge), with errors for people.

Every section of a scenario is a frozen dataclass. :func:`from_dict` builds one from a mapping,
refusing unknown keys (naming the key, the section and the file) and values of the wrong type;
range checks live in each dataclass's ``__post_init__``, so code and files share one validation.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any

__all__ = ["ConfigError", "from_dict", "to_dict", "check", "suggest"]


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


def _coerce(value: Any, hint: Any, key: str) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], key)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        args = typing.get_args(hint)
        item = args[0]
        if len(args) != 2 or args[1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(v, item, f"{key}[{i}]") for i, v in enumerate(value))
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ConfigError(f"{key}: expected a whole number, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{key}: expected a finite number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(f"[{key}] must be a table, got {value!r}")
        return from_dict(hint, value, key)
    return value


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
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    def dotted_name(key):
        if section:
            return f"{section}.{key}"
        return f"{root}.{key}" if root and not isinstance(data.get(key), dict) else key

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
