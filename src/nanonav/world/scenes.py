"""The :class:`Scene` value type and its JSON file format (``nanonav.scene/1``).

A scene is a workspace [0, Lx] x [0, Ly] x [0, Lz] (mm) with sphere and axis-aligned box
obstacles, a start and a goal. Files are validated on read; every rejection is a
:class:`SceneError` whose one-line message names the offending field, e.g.
``obstacles[3].radius: must be > 0``.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nanonav.world.files import atomic_write_text
from nanonav.world.geometry import Obstacles, obstacle_distance

FORMAT = "nanonav.scene/1"


class SceneError(ValueError):
    """A scene (file or value) breaks a validation rule; the message names the field."""


@dataclass(frozen=True)
class Sphere:
    center: tuple[float, float, float]
    radius: float


@dataclass(frozen=True)
class Box:
    min: tuple[float, float, float]
    max: tuple[float, float, float]


@dataclass(frozen=True)
class Scene:
    """An immutable planning problem. Lengths in mm.

    Attributes:
        size: workspace extent ``(Lx, Ly, Lz)``.
        spheres: sphere obstacles.
        boxes: axis-aligned box obstacles.
        start: start position.
        goal: goal position.
        meta: free-form metadata (kind, difficulty, seed, ...).
    """

    size: tuple[float, float, float]
    spheres: tuple[Sphere, ...]
    boxes: tuple[Box, ...]
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    meta: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)

    @property
    def size_array(self) -> np.ndarray:
        return np.array(self.size, dtype=np.float64)

    @property
    def start_array(self) -> np.ndarray:
        return np.array(self.start, dtype=np.float64)

    @property
    def goal_array(self) -> np.ndarray:
        return np.array(self.goal, dtype=np.float64)

    @property
    def n_obstacles(self) -> int:
        return len(self.spheres) + len(self.boxes)

    @property
    def straight_distance(self) -> float:
        """Straight-line start-goal distance (mm)."""
        return float(np.linalg.norm(self.goal_array - self.start_array))

    def obstacles(self) -> Obstacles:
        """Obstacle arrays for the geometry kernels (a fresh value each call)."""
        return Obstacles.build(
            [s.center for s in self.spheres],
            [s.radius for s in self.spheres],
            [b.min for b in self.boxes],
            [b.max for b in self.boxes],
        )

    def validate(self) -> Scene:
        """Raise :class:`SceneError` unless the scene is usable; return it otherwise."""
        return from_dict(to_dict(self))

    # ------------------------------------------------------------------ JSON

    def to_json(self) -> str:
        """The ``nanonav.scene/1`` JSON text (floats at ``repr`` precision: exact round trip).

        The scene is validated first, so no invalid file is ever written (:class:`SceneError`).
        """
        data = to_dict(self)
        from_dict(data)
        return json.dumps(data, indent=2, allow_nan=False, default=_json_default)

    @staticmethod
    def from_json(text: str) -> Scene:
        """Parse and validate scene JSON text. Raises :class:`SceneError`."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SceneError(f"scene: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        return from_dict(data)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the scene atomically (temp file + rename)."""
        atomic_write_text(Path(path), self.to_json() + "\n")

    @staticmethod
    def load(path: str | os.PathLike[str]) -> Scene:
        """Read and validate a scene file. Raises :class:`SceneError`."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise SceneError(f"scene file {str(p)!r}: cannot read ({exc.strerror})") from None
        except UnicodeDecodeError:
            raise SceneError(f"scene file {str(p)!r}: not a UTF-8 text file") from None
        return Scene.from_json(text)


# ------------------------------------------------------------------ dict <-> Scene


def _json_default(value: Any) -> Any:
    """NumPy scalars and arrays in ``meta`` are written as plain JSON numbers and lists."""
    if isinstance(value, np.generic | np.ndarray):
        return value.tolist()
    raise SceneError(f"meta: a value of type {type(value).__name__} is not JSON serialisable")


def to_dict(scene: Scene) -> dict[str, Any]:
    size: float | list[float]
    size = scene.size[0] if len(set(scene.size)) == 1 else list(scene.size)
    obstacles: list[dict[str, Any]] = [
        {"type": "sphere", "center": list(s.center), "radius": s.radius} for s in scene.spheres
    ]
    obstacles += [{"type": "box", "min": list(b.min), "max": list(b.max)} for b in scene.boxes]
    out: dict[str, Any] = {
        "format": FORMAT,
        "size": size,
        "obstacles": obstacles,
        "start": list(scene.start),
        "goal": list(scene.goal),
    }
    if scene.meta:
        out["meta"] = scene.meta
    return out


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SceneError(f"{name}: must be a number, got {type(value).__name__}")
    try:
        number = float(value)
    except OverflowError:  # an integer literal too large for a float
        number = math.inf
    if not math.isfinite(number):
        raise SceneError(f"{name}: must be finite, got {value}")
    return number


def _vec3(value: Any, name: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise SceneError(f"{name}: must be a list of 3 numbers [x, y, z]")
    x, y, z = (_number(v, f"{name}[{i}]") for i, v in enumerate(value))
    return (x, y, z)


def _keys(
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


def _size(raw: Any) -> tuple[float, float, float]:
    if isinstance(raw, list):
        size = _vec3(raw, "size")
    else:
        s = _number(raw, "size")
        size = (s, s, s)
    for i, s in enumerate(size):
        if s <= 0:
            where = f"size[{i}]" if isinstance(raw, list) else "size"
            raise SceneError(f"{where}: must be > 0 mm, got {s}")
    return size


def _obstacle(ob: Any, name: str) -> Sphere | Box:
    if not isinstance(ob, dict):
        raise SceneError(f"{name}: must be an object, got {type(ob).__name__}")
    kind = ob.get("type")
    if kind == "sphere":
        _keys(ob, name, {"type", "center", "radius"})
        center = _vec3(ob["center"], f"{name}.center")
        radius = _number(ob["radius"], f"{name}.radius")
        if radius <= 0:
            raise SceneError(f"{name}.radius: must be > 0, got {radius}")
        return Sphere(center, radius)
    if kind == "box":
        _keys(ob, name, {"type", "min", "max"})
        lo = _vec3(ob["min"], f"{name}.min")
        hi = _vec3(ob["max"], f"{name}.max")
        for k in range(3):
            if hi[k] <= lo[k]:
                raise SceneError(
                    f"{name}.max[{k}]: must be > min[{k}] (box extent must be positive), "
                    f"got min {lo[k]} max {hi[k]}"
                )
        return Box(lo, hi)
    if kind is None:
        raise SceneError(f"{name}.type: missing required field ('sphere' or 'box')")
    raise SceneError(f"{name}.type: unknown obstacle type {kind!r} (use 'sphere' or 'box')")


def from_dict(data: Any) -> Scene:
    """Build and validate a scene from parsed JSON. Raises :class:`SceneError`."""
    if not isinstance(data, dict):
        raise SceneError(f"scene: must be a JSON object, got {type(data).__name__}")
    # The format first: a file of another (say newer) format fails on that, not on its keys.
    if "format" not in data:
        raise SceneError(f"format: missing required field (expected {FORMAT!r})")
    if data["format"] != FORMAT:
        raise SceneError(f"format: unknown format {data['format']!r}, expected {FORMAT!r}")
    _keys(data, "", {"format", "size", "obstacles", "start", "goal"}, frozenset({"meta"}))
    size = _size(data["size"])
    if not isinstance(data["obstacles"], list):
        raise SceneError(f"obstacles: must be a list, got {type(data['obstacles']).__name__}")
    parsed = [_obstacle(ob, f"obstacles[{i}]") for i, ob in enumerate(data["obstacles"])]
    spheres = tuple(o for o in parsed if isinstance(o, Sphere))
    boxes = tuple(o for o in parsed if isinstance(o, Box))
    start = _vec3(data["start"], "start")
    goal = _vec3(data["goal"], "goal")
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise SceneError(f"meta: must be an object, got {type(meta).__name__}")
    scene = Scene(size, spheres, boxes, start, goal, dict(meta))
    obs = scene.obstacles()
    for name, point in (("start", start), ("goal", goal)):
        p = np.array(point)
        if np.any(p < 0) or np.any(p > np.array(size)):
            extent = " x ".join(f"[0, {s:g}]" for s in size)
            raise SceneError(f"{name}: {list(point)} lies outside the workspace {extent}")
        if obstacle_distance(p[None], obs)[0] <= 0.0:
            raise SceneError(f"{name}: {list(point)} lies inside (or on) an obstacle")
    return scene
