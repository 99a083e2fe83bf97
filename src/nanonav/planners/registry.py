"""The one table of navigators: every navigator's name, metadata and factory.

A navigator is registered once, with a :class:`NavigatorInfo` (its family, its label in
reports, the knowledge levels and robot models it flies, its shipped model and training preset
when it is learned) and a factory, which may be a ``"module:attribute"`` string imported on the
first :func:`make_planner` of the name, so listing the table never loads torch. The suites, the
CLI (its order and ``nanonav navigators``), the demo and the reports read this table; nothing
else lists navigator names.

The classical navigators register when :mod:`nanonav.planners` is imported. Every other one,
the package's own learned navigators included, comes in through the entry-point
group ``nanonav.navigators`` (:data:`ENTRY_POINTS`): each entry point names a module (or an
object in one) that registers its navigators when imported, so this package names none of
them, and a user's own package plugs in the same way.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from nanonav.world.knowledge import LEVELS

#: The entry-point group through which packages register navigators.
ENTRY_POINTS = "nanonav.navigators"
#: The families, as OMPL groups its planners (``learned``: trained policies of any kind).
FAMILIES = ("geometric", "closed-loop", "swarm", "learned")
#: The robot models (docs/design.md, *Robots*).
MODELS = ("point",)
#: What a geometric planner needs: the obstacle map (``local`` gives it none to plan on).
GEOMETRIC_KNOWLEDGE = ("full", "map")


class RegistryError(ValueError):
    """A bad registration or an unknown navigator; the message names the field or the
    choices."""


@dataclass(frozen=True)
class NavigatorInfo:
    """What the table holds about one navigator.

    Attributes:
        name: the registry name (``--planners``, rows' ``planner`` field).
        family: one of :data:`FAMILIES`.
        label: the name reports print.
        knowledge: the knowledge levels it can fly at (others it refuses).
        models: the robot models it flies (others it refuses).
        summary: one line on what it is.
        swarm: it coordinates the robots of a swarm (the swarm suite's and demo's navigators).
        checkpoint: the shipped model it flies (learned navigators), or None.
        preset: the training preset that made that model, or None.
        filters: the action filters its registration combines (learned navigators).
    """

    name: str
    family: str
    label: str
    knowledge: tuple[str, ...]
    summary: str
    models: tuple[str, ...] = MODELS
    swarm: bool = False
    checkpoint: str | None = None
    preset: str | None = None
    filters: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise RegistryError(f"family: {self.name} gives {self.family!r} (choose from "
                                f"{', '.join(FAMILIES)})")
        bad = [k for k in self.knowledge if k not in LEVELS]
        if bad or not self.knowledge:
            raise RegistryError(f"knowledge: {self.name} gives {self.knowledge!r} (a non-empty "
                                f"subset of {', '.join(LEVELS)})")

    def as_dict(self) -> dict[str, Any]:
        """The JSON object ``nanonav navigators --json`` prints for it."""
        return {"name": self.name, "family": self.family, "label": self.label,
                "knowledge": list(self.knowledge), "models": list(self.models),
                "swarm": self.swarm, "checkpoint": self.checkpoint, "preset": self.preset,
                "filters": list(self.filters), "summary": self.summary}


Factory = Callable[..., Any] | str
_TABLE: dict[str, tuple[NavigatorInfo, Factory]] = {}
_loaded_entry_points = False


def register(info: NavigatorInfo, factory: Factory) -> None:
    """Put ``info`` in the table with ``factory`` (a callable taking the navigator's keywords,
    or a ``"module:attribute"`` string naming one); a name registered twice is an error."""
    if info.name in _TABLE:
        raise RegistryError(f"name: {info.name!r} is registered already")
    if isinstance(factory, str) and ":" not in factory:
        raise RegistryError(f"factory: {factory!r} must be 'module:attribute'")
    _TABLE[info.name] = (info, factory)


def unregister(name: str) -> None:
    """Take ``name`` out of the table (a test's or a session's own navigator)."""
    if name not in _TABLE:
        raise RegistryError(f"name: {name!r} is not registered")
    del _TABLE[name]


def registered(info: NavigatorInfo) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorator: register the function it decorates as ``info``'s factory."""

    def deco(factory: Callable[..., Any]) -> Callable[..., Any]:
        register(info, factory)
        return factory

    return deco


def is_registered(name: str) -> bool:
    """Whether ``name`` is in the table already (entry points not loaded for it)."""
    return name in _TABLE


def _load_entry_points() -> None:
    """Import every entry point of :data:`ENTRY_POINTS` once (each registers on import)."""
    global _loaded_entry_points
    if _loaded_entry_points:
        return
    _loaded_entry_points = True
    for ep in metadata.entry_points(group=ENTRY_POINTS):
        ep.load()


def navigators() -> list[NavigatorInfo]:
    """Every registered navigator, in the table's order (the order reports and ``--planners
    all`` use)."""
    _load_entry_points()
    return [info for info, _ in _TABLE.values()]


def available_planners() -> list[str]:
    """Names of every registered navigator, in the table's order."""
    return [info.name for info in navigators()]


def navigator_info(name: str) -> NavigatorInfo:
    """The table's entry for ``name`` (:class:`RegistryError` naming the choices)."""
    if name not in _TABLE:
        _load_entry_points()
    if name not in _TABLE:
        raise RegistryError(f"planner: unknown planner {name!r} (choose from "
                            f"{', '.join(available_planners())})")
    return _TABLE[name][0]


def make_planner(name: str, **kwargs: Any) -> Any:
    """Build the navigator registered as ``name`` with ``kwargs``."""
    navigator_info(name)
    factory = _TABLE[name][1]
    if isinstance(factory, str):
        module, _, attr = factory.partition(":")
        factory = getattr(importlib.import_module(module), attr)
    return factory(**kwargs)


def label(name: str) -> str:
    """What reports print for navigator ``name``: its table label; for a suite's variant of a
    navigator, ``<name>-<variant>`` (``astar-bare``), the navigator's label and the variant
    (``A* bare``); anything else as it is."""
    if name not in _TABLE:
        _load_entry_points()
    if name in _TABLE:
        return _TABLE[name][0].label
    base, _, variant = name.rpartition("-")
    return f"{_TABLE[base][0].label} {variant}" if base in _TABLE else name
