"""What a navigator may know about its scene: the three knowledge levels as views.

* ``full``: the static obstacles, the flow field and every mover's motion law;
* ``map`` (the default): the static obstacles only; flow and movers are felt, not known;
* ``local``: nothing in advance; what the range sensors see within ``sense_range_mm`` of the
  robot (static obstacles and movers as they are at that step), remembered once seen.

Every navigator may also read its own position, velocity, energy and goal, and the flow velocity
at its own position (a drift it can measure): the simulator hands those out, not the view.

A navigator is handed a :class:`View` per scene and reads the world only through it, so it
cannot read around its level: ``view.scene`` is the scene *as the navigator may know it* (at
``map``: without flow and movers; at ``local``: without any obstacle, the sensed ones come from
:meth:`View.sense`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from nanonav.world.geometry import box_distance, sphere_distance
from nanonav.world.scenes import Scene

LEVELS = ("full", "map", "local")
DEFAULT_LEVEL = "map"
#: The range sensors' reach, mm (the env's default sensing range; one number for both).
DEFAULT_SENSE_RANGE = 20.0


def check_level(level: str) -> str:
    if level not in LEVELS:
        raise ValueError(f"knowledge: unknown level {level!r} (choose from {', '.join(LEVELS)})")
    return level


@dataclass
class View:
    """One scene as a navigator at ``level`` may know it.

    Attributes:
        level: ``full``, ``map`` or ``local``.
        scene: what may be read in advance (see the module docstring).
        sense_range_mm: the sensors' reach at ``local``, mm.
    """

    level: str
    scene: Scene
    sense_range_mm: float = DEFAULT_SENSE_RANGE
    _truth: Scene | None = field(default=None, repr=False)
    _seen_spheres: set[int] = field(default_factory=set, repr=False)
    _seen_boxes: set[int] = field(default_factory=set, repr=False)

    def sense(self, position: NDArray[np.float64]) -> Scene:
        """At ``local``: the static obstacles within ``sense_range_mm`` of ``position`` join
        what the navigator has seen; returns the scene of everything seen so far, the same
        object while nothing new comes into range (at ``full`` and ``map``: :attr:`scene`)."""
        if self.level != "local":
            return self.scene
        truth = self._truth
        assert truth is not None
        p = np.asarray(position, dtype=np.float64).reshape(3)
        obs = truth.obstacles()
        seen = len(self._seen_spheres) + len(self._seen_boxes)
        if obs.n_spheres:
            near = np.flatnonzero(sphere_distance(p[None], obs)[0] <= self.sense_range_mm)
            self._seen_spheres.update(int(i) for i in near)
        if obs.n_boxes:
            near = np.flatnonzero(box_distance(p[None], obs)[0] <= self.sense_range_mm)
            self._seen_boxes.update(int(i) for i in near)
        if len(self._seen_spheres) + len(self._seen_boxes) == seen:
            return self.scene
        self.scene = replace(
            self.scene,
            spheres=tuple(truth.spheres[i] for i in sorted(self._seen_spheres)),
            boxes=tuple(truth.boxes[i] for i in sorted(self._seen_boxes)),
        )
        return self.scene


def view(scene: Scene, level: str = DEFAULT_LEVEL,
         sense_range_mm: float = DEFAULT_SENSE_RANGE) -> View:
    """The :class:`View` of ``scene`` at ``level``."""
    check_level(level)
    if not (np.isfinite(sense_range_mm) and sense_range_mm > 0):
        raise ValueError(f"sense_range_mm: must be a finite number > 0 mm, got {sense_range_mm}")
    if level == "full":
        return View(level, scene, sense_range_mm)
    known = replace(scene, flow=None, movers=())
    if level == "map":
        return View(level, known, sense_range_mm)
    start = replace(known, spheres=(), boxes=())
    v = View(level, start, sense_range_mm, _truth=known)
    v.sense(scene.start_array)  # what the sensors see before the first decision
    return v
