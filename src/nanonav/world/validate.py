"""Validation: each rule one function, each refusal one line naming the field and the rule.

* File fields: a scene file (:mod:`nanonav.world.scenes`) and each of its ``/2`` keys (the
  modules of :mod:`nanonav.world.conditions`) are read with :func:`number`, :func:`vec3`,
  :func:`keys`, ...: a value that breaks a rule raises :class:`SceneError` with the field's
  path and the rule, e.g. ``obstacles[3].radius: must be > 0``, never a traceback or a
  silent default.
* Settings: every config dataclass declares its fields' rules (:func:`real`, :func:`whole`,
  :func:`flag`, :func:`one_of`) and checks them with :func:`check_settings`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np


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
             high: float = math.inf, hint: str = "") -> float:
    """A finite number > low (``strict``) or >= low, and <= high; a refusal ends with
    ``hint`` (its unit, what the bound means) in parentheses."""
    x = number(value, name)
    why = f" ({hint})" if hint else ""
    if x < low or (strict and x == low):
        raise SceneError(f"{name}: must be {'>' if strict else '>='} {low:g}, got {x}{why}")
    if x > high:
        raise SceneError(f"{name}: must be <= {high:g}, got {x:g}{why}")
    return x


def choice(value: Any, name: str, options: tuple[str, ...]) -> str:
    """One of ``options``."""
    if not isinstance(value, str) or value not in options:
        allowed = ", ".join(repr(o) for o in options)
        raise SceneError(f"{name}: must be one of {allowed}, got {value!r}")
    return value


def nonempty_list(value: Any, name: str, *, most: int | None = None) -> list[Any]:
    """A list with at least one item (an empty one is a key to leave out) and at most
    ``most`` (None: any number)."""
    if not isinstance(value, list):
        raise SceneError(f"{name}: must be a list, got {type(value).__name__}")
    if not value:
        raise SceneError(f"{name}: must not be empty (leave the key out instead)")
    if most is not None and len(value) > most:
        raise SceneError(f"{name}: at most {most} entries, got {len(value)}")
    return value


# ------------------------------------------------------------------ settings (config dataclasses)
#
# A settings dataclass declares each field with the rule its value must keep, next to its
# default (``dt: float = real(1.0, low=0.0, low_open=True)``), and its ``__post_init__`` calls
# :func:`check_settings` once: every class gives the same one-line refusal, naming the field
# and the rule (``PhysicsParams.dt: must be a finite number > 0, got 0``), and rules that tie
# fields together stay in the class's own ``__post_init__``.


@dataclass(frozen=True)
class Rule:
    """What a setting's value must be.

    Attributes:
        kind: ``real`` (a finite number, not a bool), ``whole`` (an integer, not a bool),
            ``flag`` (True or False) or ``choice`` (one of ``choices``).
        low, high: bounds of a number (None: none); ``low_open`` / ``high_open`` exclude them.
        choices: the values a ``choice`` may take.
        optional: None is allowed too.
    """

    kind: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[Any, ...] = ()
    optional: bool = False

    def describe(self) -> str:
        """The rule as a refusal says it (``a finite number in [0, 1]``)."""
        if self.kind == "flag":
            text = "true or false"
        elif self.kind == "choice":
            text = "one of " + ", ".join(repr(c) for c in self.choices)
        else:
            text = "a finite number" if self.kind == "real" else "an integer"
            if self.low is not None and self.high is not None:
                text += (f" in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}"
                         f"{')' if self.high_open else ']'}")
            elif self.low is not None:
                text += f" {'>' if self.low_open else '>='} {self.low:g}"
            elif self.high is not None:
                text += f" {'<' if self.high_open else '<='} {self.high:g}"
        return text + (" or None" if self.optional else "")

    def holds(self, value: Any) -> bool:
        """Whether ``value`` keeps the rule."""
        if value is None:
            return self.optional
        if self.kind == "flag":
            return isinstance(value, bool)
        if self.kind == "choice":
            return any(value == c and type(value) is type(c) for c in self.choices)
        if isinstance(value, bool | np.bool_) or not isinstance(
                value, int | float | np.integer | np.floating):
            return False
        if self.kind == "whole" and not isinstance(value, int | np.integer):
            return False
        if not math.isfinite(value):
            return False
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return self.high is None or not (value > self.high
                                         or (self.high_open and value == self.high))


def _setting(default: Any, rule: Rule) -> Any:
    return field(default=default, metadata={"rule": rule})


def real(default: float | None, *, low: float | None = None, high: float | None = None,
         low_open: bool = False, high_open: bool = False, optional: bool = False) -> Any:
    """A field holding a finite number in the given bounds (``optional``: or None)."""
    return _setting(default, Rule("real", low, high, low_open, high_open, (), optional))


def positive(default: float) -> Any:
    """A field holding a finite number > 0."""
    return real(default, low=0.0, low_open=True)


def nonnegative(default: float) -> Any:
    """A field holding a finite number >= 0."""
    return real(default, low=0.0)


def fraction(default: float) -> Any:
    """A field holding a finite number in [0, 1] (a probability, a share)."""
    return real(default, low=0.0, high=1.0)


def whole(default: int | None, *, low: int | None = None, high: int | None = None,
          optional: bool = False) -> Any:
    """A field holding an integer in ``[low, high]`` (``optional``: or None)."""
    return _setting(default, Rule("whole", low, high, optional=optional))


def flag(default: bool) -> Any:
    """A field holding True or False."""
    return _setting(default, Rule("flag"))


def one_of(default: Any, choices: Sequence[Any]) -> Any:
    """A field holding one of ``choices``."""
    return _setting(default, Rule("choice", choices=tuple(choices)))


def check_settings(obj: Any, prefix: str = "", error: type[Exception] = ValueError) -> None:
    """Raise ``error`` (``{prefix}{field}: must be {rule}, got {value!r}``) for the first field
    of the dataclass ``obj`` whose value breaks the :class:`Rule` it was declared with."""
    for f in fields(obj):
        rule = f.metadata.get("rule")
        if rule is None:
            continue
        value = getattr(obj, f.name)
        if not rule.holds(value):
            raise error(f"{prefix}{f.name}: must be {rule.describe()}, got {value!r}")
