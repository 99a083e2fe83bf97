"""Type checks for settings read from files (presets, saved configs) before they are used.

A YAML preset is data a person typed: ``batch_size: 32.7``, ``batch_size: true`` or
``lr: "abc"`` must fail with one line naming the field, not train with a fractional batch or
crash inside a comparison. :func:`check_values` checks a mapping against a dataclass's field
types (from its annotations), so every settings dataclass gets the same rule for free.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any


def check_values(cls: type, values: Mapping[str, Any], where: str) -> None:
    """Raise ``ValueError`` (``where.key: must be an integer, got 32.7``) unless every key of
    ``values`` is a field of the dataclass ``cls`` and its value fits the field's type.

    Checked: ``bool``, ``int`` (not a bool, not a float), ``float`` (an int or a finite float,
    not a bool), ``str``, ``X | None``, ``tuple[T, ...]`` (a list or tuple of T) and
    ``dict[str, ...]`` (a mapping with string keys; values are left to the owner). Other
    types are left to the dataclass's own validation.
    """
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    for key, value in values.items():
        if key not in known:
            raise ValueError(f"{where}.{key}: unknown setting (known: {', '.join(sorted(known))})")
        problem = _problem(value, hints.get(key, Any))
        if problem:
            raise ValueError(f"{where}.{key}: must be {problem}, got {_show(value)}")


def _problem(value: Any, hint: Any) -> str | None:
    """What ``value`` should have been for ``hint`` (None when it fits)."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(hint)
        problems = [_problem(value, h) for h in options]
        if any(p is None for p in problems):
            return None
        return " or ".join(p for p in problems if p)
    if hint is type(None):
        return None if value is None else "null"
    if hint is bool:
        return None if isinstance(value, bool) else "true or false"
    if hint is int:
        return None if isinstance(value, int) and not isinstance(value, bool) else "an integer"
    if hint is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        return None if ok and math.isfinite(value) else "a finite number"
    if hint is str:
        return None if isinstance(value, str) else "a string"
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, list | tuple):
            return "a list"
        if len(args) == 2 and args[1] is Ellipsis:
            for v in value:
                p = _problem(v, args[0])
                if p:
                    return f"a list of {_plural(p)}"
        return None
    if origin is dict:
        if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
            return "a mapping of names to values"
        return None
    return None


def _plural(problem: str) -> str:
    for article in ("an ", "a "):
        if problem.startswith(article):
            return problem[len(article):] + "s"
    return problem


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."
