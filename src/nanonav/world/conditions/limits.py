"""The episode's budget (the ``limits`` key of ``nanonav.scene/2``).

A scene may set its step limit and energy budget in workspace lengths L
(:func:`nanonav.world.scenes.scene_physics` turns them into the physics the simulator flies):
scenes whose paths are long by design (mazes, traps) carry 10 and 10, so any navigator flying
one gets the budget it needs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from nanonav.world.validate import bounded, keys

#: The scene-file keys this module reads and writes.
KEYS = ("limits",)
#: Largest episode budget a scene may ask for, in workspace lengths: with the largest
#: workspace a scene may have it bounds every flight's step count.
MAX_LIMIT_LENGTHS = 100.0
#: Smallest, in workspace lengths: a tenth of the workspace still gives every flight at least
#: one step (a budget of 1e-310 L rounded to a step limit of none).
MIN_LIMIT_LENGTHS = 0.1


@dataclass(frozen=True)
class Limits:
    """The episode's budget in workspace lengths L (None: the physics' default).

    Attributes:
        step_lengths: step limit ceil(step_lengths * L / (v_max dt)) (default 4).
        energy_lengths: a full energy budget drives energy_lengths * L at v_max (default 3).
    """

    step_lengths: float | None = None
    energy_lengths: float | None = None


#: The physics' default budget.
DEFAULT_LIMITS = Limits()


def read(data: dict[str, Any], size: tuple[float, float, float]) -> dict[str, Any]:
    """The :class:`~nanonav.world.scenes.Scene` fields of ``data``'s ``limits`` key (none when
    absent)."""
    if "limits" not in data:
        return {}
    raw = data["limits"]
    keys(raw, "limits", set(), frozenset({"step_lengths", "energy_lengths"}))
    return {"limits": Limits(*(bounded(raw[k], f"limits.{k}", low=MIN_LIMIT_LENGTHS,
                                       strict=False, high=MAX_LIMIT_LENGTHS)
                               if k in raw else None
                               for k in ("step_lengths", "energy_lengths")))}


def write(scene: Any) -> dict[str, Any]:
    """The ``limits`` key of ``scene`` (the budgets it sets; none at the defaults)."""
    if scene.limits == DEFAULT_LIMITS:
        return {}
    lim = scene.limits
    return {"limits": {k: v for k, v in (("step_lengths", lim.step_lengths),
                                         ("energy_lengths", lim.energy_lengths))
                       if v is not None}}
