"""Validation of file fields: each rule one function, each refusal one line naming the field.

A scene file (:mod:`nanonav.world.scenes`) and each of its ``/2`` keys (the modules of
:mod:`nanonav.world.conditions`) are read with these: a value that breaks a rule raises
:class:`SceneError` with the field's path and the rule, e.g. ``obstacles[3].radius: must be
> 0``, never a traceback or a silent default.
"""

from __future__ import annotations

import math
from typing import Any


class SceneError(ValueError):
    """A scene (file or value) breaks a validation rule; the message names the field."""


def number(value: Any, name: str) -> float:
    """A finite real number (not a bool), or :class:`SceneError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SceneError(f"{name}: must be a number, got {type(value).__name__}")
    try:
        x = float(value)
    except OverflowError:  # an integer literal too large for a float
        x = math.inf
    if not math.isfinite(x):
        shown = f"a {_digits(value)}-digit number" if isinstance(value, int) else value
        raise SceneError(f"{name}: must be finite, got {shown}")
    return x


def _digits(n: int) -> int:
    """Decimal digits of ``n`` (also past Python's 4300-digit ``str`` limit)."""
    try:
        return len(str(abs(n)))
    except ValueError:
        return int(abs(n).bit_length() * math.log10(2)) + 1


def vec3(value: Any, name: str) -> tuple[float, float, float]:
    """A list of 3 finite numbers, as a tuple."""
    if not isinstance(value, list) or len(value) != 3:
        raise SceneError(f"{name}: must be a list of 3 numbers [x, y, z]")
    x, y, z = (number(v, f"{name}[{i}]") for i, v in enumerate(value))
    return (x, y, z)


def keys(
    obj: Any, name: str, required: set[str], optional: frozenset[str] = frozenset()
) -> None:
    """Check an object's keys: every required one present, nothing unknown (typos fail)."""
    prefix = f"{name}." if name else ""
    if not isinstance(obj, dict):
        raise SceneError(f"{name or 'scene'}: must be an object, got {type(obj).__name__}")
    for key in sorted(required):
        if key not in obj:
            raise SceneError(f"{prefix}{key}: missing required field")
    unknown = sorted(set(obj) - required - optional, key=str)
    if unknown:
        allowed = ", ".join(sorted(required | optional))
        raise SceneError(f"{prefix}{unknown[0]}: unknown field (allowed: {allowed})")


def bounded(value: Any, name: str, *, low: float = 0.0, strict: bool = True,
             high: float = math.inf) -> float:
    """A finite number > low (``strict``) or >= low, and <= high."""
    x = number(value, name)
    if x < low or (strict and x == low):
        raise SceneError(f"{name}: must be {'>' if strict else '>='} {low:g}, got {x}")
    if x > high:
        raise SceneError(f"{name}: must be <= {high:g}, got {x:g}")
    return x


def choice(value: Any, name: str, options: tuple[str, ...]) -> str:
    """One of ``options``."""
    if not isinstance(value, str) or value not in options:
        allowed = ", ".join(repr(o) for o in options)
        raise SceneError(f"{name}: must be one of {allowed}, got {value!r}")
    return value


def nonempty_list(value: Any, name: str) -> list[Any]:
    """A list with at least one item (an empty one is a key to leave out)."""
    if not isinstance(value, list):
        raise SceneError(f"{name}: must be a list, got {type(value).__name__}")
    if not value:
        raise SceneError(f"{name}: must not be empty (leave the key out instead)")
    return value
