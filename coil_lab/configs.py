"""Strict configs: each setting's range beside the setting, one loader for every config dataclass.

A config is a frozen dataclass whose ranged fields are declared with :func:`ranged`
(``speed: float = ranged(1.0, 0, 100, lo_open=True)``). Its ``__post_init__`` calls
:func:`check_ranges`, so a config built in code is held to the same ranges as one read
from a file. :func:`load` reads a mapping (a JSON object) into a config: unknown keys are
refused naming them and the known ones, nested config fields are read the same way, and
every refusal is one :class:`ConfigError` line naming the setting and the value.
:func:`coerce` takes a config, a mapping or ``None`` (the defaults).

This module sits at the bottom of the package (beside :mod:`coil_lab.seeding`): the
simulation, perception, environment, robot and experiment configs all use it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, TypeVar

C = TypeVar("C")


class ConfigError(ValueError):
    """A setting that is unknown, of the wrong type or out of its range (one line naming it)."""


def ranged(default, lo=None, hi=None, *, lo_open: bool = False, hi_open: bool = False, integer: bool = False):
    """A dataclass field with a range: ``lo``/``hi`` (closed unless ``*_open``), whole numbers if ``integer``."""
    return dataclasses.field(default=default, metadata={"range": (lo, hi, lo_open, hi_open, integer)})


def choice(default, *options):
    """A dataclass field that takes one of ``options`` (strings)."""
    return dataclasses.field(default=default, metadata={"choices": tuple(options)})


def _show(value) -> str:
    return repr(value) if isinstance(value, str) else str(value)[:60]


def describe_range(lo, hi, lo_open, hi_open, integer) -> str:
    kind = "a whole number" if integer else "a number"
    if lo is not None and hi is not None:
        if not (lo_open or hi_open):
            return f"{kind} from {lo:g} to {hi:g}"
        return f"{kind} {'above' if lo_open else 'at least'} {lo:g} and {'below' if hi_open else 'at most'} {hi:g}"
    if lo is not None:
        return f"{kind} {'above' if lo_open else 'at least'} {lo:g}"
    if hi is not None:
        return f"{kind} {'below' if hi_open else 'at most'} {hi:g}"
    return f"a finite {kind.split()[-1]}"


def range_problem(value, lo=None, hi=None, lo_open=False, hi_open=False, integer=False) -> str | None:
    """What ``value`` must be, or None when it is in the range."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
        return describe_range(lo, hi, lo_open, hi_open, integer)
    if not math.isfinite(value):
        return describe_range(lo, hi, lo_open, hi_open, integer)
    if lo is not None and (value <= lo if lo_open else value < lo):
        return describe_range(lo, hi, lo_open, hi_open, integer)
    if hi is not None and (value >= hi if hi_open else value > hi):
        return describe_range(lo, hi, lo_open, hi_open, integer)
    return None


def check_ranges(obj, where: str) -> None:
    """Raise :class:`ConfigError` for the first field of ``obj`` outside its :func:`ranged` / :func:`choice`."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if "range" in f.metadata:
            problem = range_problem(value, *f.metadata["range"])
        elif "choices" in f.metadata:
            options = f.metadata["choices"]
            problem = None if isinstance(value, str) and value in options else "one of " + ", ".join(options)
        else:
            continue
        if problem:
            raise ConfigError(f"{_join(where, f.name)} = {_show(value)}: must be {problem}")


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else str(key)


def _config_fields(cls) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls)}


def load(cls: type[C], data, where: str = "", base: C | None = None, source: str = "") -> C:
    """``data`` (a mapping) as a ``cls`` config: ``base`` (default ``cls()``) with the given settings replaced.

    Nested config fields (a dataclass value in ``base``) are read from nested mappings the same way.
    ``where`` is the dotted name of the config's place (``"sim"``); ``source`` (a file) starts each message.
    Raises one-line :class:`ConfigError` for a non-mapping, an unknown key, or a value the config refuses.
    """
    if not source:
        return _load(cls, data, where, base)
    try:
        return _load(cls, data, where, base)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def _load(cls, data, where: str, base):
    if base is None:
        base = cls()
    if data is None:
        return base
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where + ' ' if where else ''}settings must be a mapping (a JSON object), "
                          f"got {type(data).__name__}")
    known = _config_fields(cls)
    unknown = sorted(str(k) for k in data if k not in known)
    if unknown:
        raise ConfigError(f"{where + ': ' if where else ''}unknown setting(s) {', '.join(unknown)}; "
                          f"known: {', '.join(sorted(known))}")
    values: dict[str, Any] = {}
    for key, value in data.items():
        current = getattr(base, key)
        if dataclasses.is_dataclass(current) and not isinstance(current, type):
            values[key] = _load(type(current), value, _join(where, key), current)
        else:
            values[key] = value
    try:
        return dataclasses.replace(base, **values)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        message = " ".join(str(exc).split())
        raise ConfigError(message if not where or message.startswith(where) else f"{where}: {message}") from None


def coerce(cls: type[C], value, where: str) -> C:
    """A ``cls`` config from a ``cls`` (as it is), a mapping (:func:`load`, or ``cls.from_dict`` when the
    class has one) or ``None`` (the defaults)."""
    if isinstance(value, cls):
        return value
    if value is None:
        return cls()
    if isinstance(value, Mapping):
        from_dict = getattr(cls, "from_dict", None)
        return from_dict(dict(value)) if from_dict is not None else load(cls, value, where)
    raise ConfigError(f"{where}: expected a {cls.__name__} or a mapping, got {type(value).__name__}")


__all__ = ["ConfigError", "check_ranges", "choice", "coerce", "describe_range", "load", "range_problem", "ranged"]
