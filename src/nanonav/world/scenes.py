"""The :class:`Scene` value type and its JSON file formats (``nanonav.scene/1`` and ``/2``).

A scene is a workspace [0, Lx] x [0, Ly] x [0, Lz] (mm) with sphere and axis-aligned box
obstacles, a start and a goal. Files are validated on read; every rejection is a
:class:`SceneError` whose one-line message names the offending field, e.g.
``obstacles[3].radius: must be > 0``.

Format ``/2`` adds the *conditions* of docs/design.md: ``flow`` (:mod:`nanonav.world.flows`),
``noise``, ``movers`` (:mod:`nanonav.world.movers`), ``robots``, ``robot_radius`` and
``limits``. Their defaults are the calm world of ``/1`` (no flow, no extra noise, nothing
moving, one point robot, the default budgets), a ``/1`` file means what it always meant, and
a ``/1`` file carrying any of these keys is refused (unknown field). A scene is written as
``/1`` when all its conditions are calm and as ``/2`` otherwise, each condition only when it
differs from calm; so every file this module writes reads back to an equal scene and is
written again byte for byte.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from nanonav.world.files import atomic_write_text
from nanonav.world.flows import (
    ABC_DEFAULTS,
    AXES,
    PROFILES,
    ABCFlow,
    FlowSpec,
    PoiseuilleFlow,
    TaylorGreenFlow,
    UniformFlow,
    flow_to_dict,
)
from nanonav.world.geometry import Obstacles, obstacle_distance, wall_distance
from nanonav.world.movers import LinearMotion, Motion, Mover, OscillateMotion, mover_to_dict
from nanonav.world.physics import D_SAFE, PhysicsParams

FORMAT = "nanonav.scene/1"
FORMAT_V2 = "nanonav.scene/2"
#: The keys that only a ``/2`` file may carry.
CONDITION_KEYS = ("flow", "noise", "movers", "robots", "robot_radius", "limits")
#: Largest workspace side a scene file may have, mm. Step limits and grids grow with the size
#: (a 1e9 mm scene flew toward a step limit of 4e9); the paper's scenes are 50-200 mm.
MAX_SIZE_MM = 1000.0
#: Largest episode budget a scene may ask for, in workspace lengths (``limits``): with
#: MAX_SIZE_MM it bounds every flight to 1e5 steps.
MAX_LIMIT_LENGTHS = 100.0
#: Deepest nesting of objects and lists in a scene file (the format needs 5).
MAX_DEPTH = 32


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
class Noise:
    """Extra disturbance: ``disturbance_D`` (mm^2/s) is added to the thermal diffusion
    (quoted as the Peclet number v_max * 1 mm / D)."""

    disturbance_D: float = 0.0  # the file's key, as docs/design.md spells it


@dataclass(frozen=True)
class Limits:
    """The episode's budget in workspace lengths L (None: the physics' default).

    Attributes:
        step_lengths: step limit ceil(step_lengths * L / (v_max dt)) (default 4).
        energy_lengths: a full energy budget drives energy_lengths * L at v_max (default 3).
    """

    step_lengths: float | None = None
    energy_lengths: float | None = None


@dataclass(frozen=True)
class Robot:
    """One robot of a swarm scene: its start and goal (mm)."""

    start: tuple[float, float, float]
    goal: tuple[float, float, float]


@dataclass(frozen=True)
class Scene:
    """An immutable planning problem. Lengths in mm.

    Attributes:
        size: workspace extent ``(Lx, Ly, Lz)``.
        spheres: sphere obstacles.
        boxes: axis-aligned box obstacles.
        start: start position (the first robot's in a swarm scene).
        goal: goal position (the first robot's in a swarm scene).
        meta: free-form metadata (kind, difficulty, seed, ...).
        flow: background flow field (None: still fluid).
        noise: extra disturbance diffusion.
        movers: moving spheres.
        robots: the swarm's robots, the first one at ``start``/``goal`` (empty: one robot).
        robot_radius: robot body radius for robot-robot and robot-mover contact, mm (0: a
            point, as in ``/1``).
        limits: the episode's step and energy budget (see :func:`scene_physics`).
    """

    size: tuple[float, float, float]
    spheres: tuple[Sphere, ...]
    boxes: tuple[Box, ...]
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    meta: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)
    flow: FlowSpec | None = None
    noise: Noise = Noise()
    movers: tuple[Mover, ...] = ()
    robots: tuple[Robot, ...] = ()
    robot_radius: float = 0.0
    limits: Limits = Limits()

    @property
    def is_calm(self) -> bool:
        """No conditions beyond ``/1``'s: such a scene is written as a ``/1`` file."""
        return not _conditions_to_dict(self)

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
        """The scene's JSON text, ``nanonav.scene/1`` when calm, ``/2`` otherwise (floats at
        ``repr`` precision: exact round trip).

        The scene is validated first, so no invalid file is ever written (:class:`SceneError`).
        """
        data = to_dict(self)
        from_dict(data)
        return json.dumps(data, indent=2, allow_nan=False, default=_json_default)

    @staticmethod
    def from_json(text: str) -> Scene:
        """Parse and validate scene JSON text. Raises :class:`SceneError`."""
        try:
            raw = json.loads(text, parse_int=_Raw, parse_float=_Raw, parse_constant=_Raw,
                             object_pairs_hook=_Pairs)
        except json.JSONDecodeError as exc:
            raise SceneError(f"scene: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        except RecursionError:
            raise SceneError(f"scene: nested too deeply (a scene file needs at most "
                             f"{MAX_DEPTH} levels)") from None
        return from_dict(_resolve(raw, "", 0))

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
    conditions = _conditions_to_dict(scene)
    out: dict[str, Any] = {
        "format": FORMAT_V2 if conditions else FORMAT,
        "size": size,
        "obstacles": obstacles,
        "start": list(scene.start),
        "goal": list(scene.goal),
    }
    if scene.meta:
        out["meta"] = scene.meta
    out.update(conditions)
    return out


class _Raw(str):
    """A JSON number (or NaN/Infinity) as written, converted by :func:`_resolve`, which
    knows the field's name for the error."""


class _Pairs(list):
    """A JSON object's (key, value) pairs in file order, duplicates kept for :func:`_resolve`."""


def _resolve(value: Any, name: str, depth: int) -> Any:
    """Plain Python values from :meth:`Scene.from_json`'s raw parse, refusing (one line naming
    the field) a duplicate key, nesting deeper than :data:`MAX_DEPTH`, a non-finite or huge
    number."""
    where = name or "scene"
    if isinstance(value, _Pairs | list) and depth >= MAX_DEPTH:
        raise SceneError(f"{where}: nested deeper than {MAX_DEPTH} levels")
    if isinstance(value, _Pairs):
        out: dict[str, Any] = {}
        for key, v in value:
            field_name = f"{name}.{key}" if name else key
            if key in out:
                raise SceneError(f"{field_name}: duplicate key (give each field once)")
            out[key] = _resolve(v, field_name, depth + 1)
        return out
    if isinstance(value, list):
        return [_resolve(v, f"{where}[{i}]", depth + 1) for i, v in enumerate(value)]
    if isinstance(value, _Raw):
        text = str(value)
        constants = {"NaN": "nan", "Infinity": "inf", "-Infinity": "-inf"}
        if text in constants:
            raise SceneError(f"{where}: must be finite, got {constants[text]}")
        is_int = not any(c in text for c in ".eE")
        if is_int and len(text.lstrip("-")) <= 30:
            return int(text)
        try:
            number = float(text)  # a float, or an integer too long to be a seed or a count
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            shown = f"a {len(text.lstrip('-'))}-digit number" if is_int else text[:30]
            raise SceneError(f"{where}: must be finite, got {shown}")
        return number
    return value


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SceneError(f"{name}: must be a number, got {type(value).__name__}")
    try:
        number = float(value)
    except OverflowError:  # an integer literal too large for a float
        number = math.inf
    if not math.isfinite(number):
        shown = f"a {_digits(value)}-digit number" if isinstance(value, int) else value
        raise SceneError(f"{name}: must be finite, got {shown}")
    return number


def _digits(n: int) -> int:
    """Decimal digits of ``n`` (also past Python's 4300-digit ``str`` limit)."""
    try:
        return len(str(abs(n)))
    except ValueError:
        return int(abs(n).bit_length() * math.log10(2)) + 1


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
        where = f"size[{i}]" if isinstance(raw, list) else "size"
        if s <= 0:
            raise SceneError(f"{where}: must be > 0 mm, got {s}")
        if s > MAX_SIZE_MM:
            raise SceneError(f"{where}: must be <= {MAX_SIZE_MM:g} mm, got {s:g}")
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
    if data["format"] not in (FORMAT, FORMAT_V2):
        raise SceneError(
            f"format: unknown format {data['format']!r}, expected {FORMAT!r} or {FORMAT_V2!r}"
        )
    if data["format"] == FORMAT:
        for key in CONDITION_KEYS:
            if key in data:
                raise SceneError(
                    f"{key}: unknown field in a {FORMAT!r} file (conditions need {FORMAT_V2!r})"
                )
    _keys(data, "", {"format", "size", "obstacles", "start", "goal"},
          frozenset({"meta", *CONDITION_KEYS}))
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
    scene = Scene(size, spheres, boxes, start, goal, dict(meta), **_conditions(data, size))
    obs = scene.obstacles()
    robot_ends = [(f"robots[{i}].{end}", getattr(r, end))
                  for i, r in enumerate(scene.robots) for end in ("start", "goal")]
    for name, point in (("start", start), ("goal", goal), *robot_ends):
        p = np.array(point)
        if np.any(p < 0) or np.any(p > np.array(size)):
            extent = " x ".join(f"[0, {s:g}]" for s in size)
            raise SceneError(f"{name}: {list(point)} lies outside the workspace {extent}")
        if obstacle_distance(p[None], obs)[0] <= 0.0:
            raise SceneError(f"{name}: {list(point)} lies inside (or on) an obstacle")
        clearance = min(float(obstacle_distance(p[None], obs)[0]),
                        float(wall_distance(p[None], size)[0]))
        if clearance < D_SAFE:
            raise SceneError(f"{name}: {list(point)} is {clearance:.3g} mm from a wall or an "
                             f"obstacle, must be at least d_safe = {D_SAFE:g} mm (no planner "
                             "keeps its clearance there)")
    _check_placement(scene)
    return scene


# ------------------------------------------------------------------ format /2: conditions


def _conditions_to_dict(scene: Scene) -> dict[str, Any]:
    """The ``/2`` keys of a scene, each only where it differs from calm."""
    out: dict[str, Any] = {}
    if scene.flow is not None:
        out["flow"] = flow_to_dict(scene.flow)
    if scene.noise != Noise():
        out["noise"] = {"disturbance_D": scene.noise.disturbance_D}
    if scene.movers:
        out["movers"] = [mover_to_dict(m) for m in scene.movers]
    if scene.robots:
        out["robots"] = [{"start": list(r.start), "goal": list(r.goal)} for r in scene.robots]
    if scene.robot_radius != 0.0:
        out["robot_radius"] = scene.robot_radius
    if scene.limits != Limits():
        lim = scene.limits
        out["limits"] = {k: v for k, v in (("step_lengths", lim.step_lengths),
                                            ("energy_lengths", lim.energy_lengths))
                         if v is not None}
    return out


def _bounded(value: Any, name: str, *, low: float = 0.0, strict: bool = True,
             high: float = math.inf) -> float:
    """A finite number > low (``strict``) or >= low, and <= high."""
    x = _number(value, name)
    if x < low or (strict and x == low):
        raise SceneError(f"{name}: must be {'>' if strict else '>='} {low:g}, got {x}")
    if x > high:
        raise SceneError(f"{name}: must be <= {high:g}, got {x:g}")
    return x


def _choice(value: Any, name: str, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        allowed = ", ".join(repr(o) for o in options)
        raise SceneError(f"{name}: must be one of {allowed}, got {value!r}")
    return value


def _list(value: Any, name: str) -> list[Any]:
    if not isinstance(value, list):
        raise SceneError(f"{name}: must be a list, got {type(value).__name__}")
    if not value:
        raise SceneError(f"{name}: must not be empty (leave the key out instead)")
    return value


def _flow(raw: Any) -> FlowSpec:
    if not isinstance(raw, dict):
        raise SceneError(f"flow: must be an object, got {type(raw).__name__}")
    kind = _choice(raw.get("type"), "flow.type", ("uniform", "poiseuille", "taylor_green", "abc"))
    if kind == "uniform":
        _keys(raw, "flow", {"type", "velocity"})
        return UniformFlow(_vec3(raw["velocity"], "flow.velocity"))
    if kind == "poiseuille":
        _keys(raw, "flow", {"type", "axis", "profile", "max_speed"}, frozenset({"normal"}))
        axis = _choice(raw["axis"], "flow.axis", AXES)
        profile = _choice(raw["profile"], "flow.profile", PROFILES)
        speed = _number(raw["max_speed"], "flow.max_speed")
        normal = None
        if profile == "pipe" and "normal" in raw:
            raise SceneError("flow.normal: only a slit has a wall normal (remove it for a pipe)")
        if profile == "slit":
            if "normal" not in raw:
                raise SceneError("flow.normal: missing required field (the slit's wall-normal "
                                 "axis, 'x', 'y' or 'z')")
            normal = _choice(raw["normal"], "flow.normal", AXES)
            if normal == axis:
                raise SceneError(f"flow.normal: must differ from flow.axis ({axis!r})")
        return PoiseuilleFlow(axis, profile, speed, normal)
    optional = frozenset({"A", "B", "C"}) if kind == "abc" else frozenset()
    _keys(raw, "flow", {"type", "speed", "wavelength"}, optional)
    speed = _bounded(raw["speed"], "flow.speed", strict=False)
    wavelength = _bounded(raw["wavelength"], "flow.wavelength")
    if kind == "taylor_green":
        return TaylorGreenFlow(speed, wavelength)
    a, b, c = (_number(raw.get(k, d), f"flow.{k}") for k, d in zip("ABC", ABC_DEFAULTS,
                                                                  strict=True))
    if a == b == c == 0.0:
        raise SceneError("flow.A: A, B and C must not all be 0")
    return ABCFlow(speed, wavelength, a, b, c)


def _motion(raw: Any, name: str) -> Motion:
    if not isinstance(raw, dict):
        raise SceneError(f"{name}: must be an object, got {type(raw).__name__}")
    kind = _choice(raw.get("type"), f"{name}.type", ("linear", "oscillate"))
    if kind == "linear":
        _keys(raw, name, {"type", "velocity"})
        return LinearMotion(_vec3(raw["velocity"], f"{name}.velocity"))
    _keys(raw, name, {"type", "amplitude", "period"}, frozenset({"phase"}))
    return OscillateMotion(_vec3(raw["amplitude"], f"{name}.amplitude"),
                           _bounded(raw["period"], f"{name}.period"),
                           _number(raw.get("phase", 0.0), f"{name}.phase"))


def _mover(raw: Any, name: str, size: tuple[float, float, float]) -> Mover:
    if not isinstance(raw, dict):
        raise SceneError(f"{name}: must be an object, got {type(raw).__name__}")
    _keys(raw, name, {"type", "center", "radius", "motion"})
    _choice(raw["type"], f"{name}.type", ("sphere",))
    center = _vec3(raw["center"], f"{name}.center")
    radius = _bounded(raw["radius"], f"{name}.radius")
    motion = _motion(raw["motion"], f"{name}.motion")
    if isinstance(motion, LinearMotion):  # it reflects off the walls: it must fit between them
        if 2.0 * radius > min(size):
            raise SceneError(f"{name}.radius: a linear mover must fit the workspace "
                             f"(radius <= {0.5 * min(size):g} mm), got {radius}")
        if any(not radius <= c <= s - radius for c, s in zip(center, size, strict=True)):
            raise SceneError(f"{name}.center: a linear mover's sphere must lie inside the "
                             f"workspace (each coordinate in [radius, L - radius]), got "
                             f"{list(center)}")
    elif any(not 0.0 <= c <= s for c, s in zip(center, size, strict=True)):
        raise SceneError(f"{name}.center: must lie inside the workspace, got {list(center)}")
    return Mover(center, radius, motion)


def _robot(raw: Any, name: str) -> Robot:
    _keys(raw, name, {"start", "goal"})
    return Robot(_vec3(raw["start"], f"{name}.start"), _vec3(raw["goal"], f"{name}.goal"))


def _conditions(data: dict[str, Any], size: tuple[float, float, float]) -> dict[str, Any]:
    """Parse the ``/2`` keys present in ``data`` into :class:`Scene` keyword arguments."""
    out: dict[str, Any] = {}
    if "flow" in data:
        out["flow"] = _flow(data["flow"])
    if "noise" in data:
        _keys(data["noise"], "noise", {"disturbance_D"})
        out["noise"] = Noise(_bounded(data["noise"]["disturbance_D"], "noise.disturbance_D",
                                      strict=False))
    if "movers" in data:
        out["movers"] = tuple(_mover(m, f"movers[{i}]", size)
                              for i, m in enumerate(_list(data["movers"], "movers")))
    if "robots" in data:
        out["robots"] = tuple(_robot(r, f"robots[{i}]")
                              for i, r in enumerate(_list(data["robots"], "robots")))
    if "robot_radius" in data:
        out["robot_radius"] = _bounded(data["robot_radius"], "robot_radius", strict=False)
    if "limits" in data:
        raw = data["limits"]
        _keys(raw, "limits", set(), frozenset({"step_lengths", "energy_lengths"}))
        out["limits"] = Limits(*(_bounded(raw[k], f"limits.{k}", high=MAX_LIMIT_LENGTHS)
                                 if k in raw else None
                                 for k in ("step_lengths", "energy_lengths")))
    return out


def _check_placement(scene: Scene) -> None:
    """The swarm's first robot is the top-level start/goal; starts (and goals) keep
    2 robot_radius + d_safe apart; at t = 0 every mover keeps d_safe (beyond contact) from
    every start and goal."""
    robots = scene.robots
    if robots and (robots[0].start != scene.start or robots[0].goal != scene.goal):
        end = "start" if robots[0].start != scene.start else "goal"
        raise SceneError(f"robots[0].{end}: must equal the top-level {end} (the first robot's)")
    gap = 2.0 * scene.robot_radius + D_SAFE
    for end in ("start", "goal"):
        points = np.array([getattr(r, end) for r in robots]).reshape(-1, 3)
        for i in range(1, len(points)):
            dist = np.linalg.norm(points[:i] - points[i], axis=1)
            j = int(np.argmin(dist))
            if dist[j] < gap:
                raise SceneError(f"robots[{i}].{end}: {dist[j]:.3g} mm from robots[{j}].{end}, "
                                 f"must be at least 2 * robot_radius + d_safe = {gap:g} mm")
    ends = [("start", scene.start), ("goal", scene.goal)]
    ends += [(f"robots[{i}].{e}", getattr(r, e)) for i, r in enumerate(robots) for e in
             ("start", "goal")]
    for i, m in enumerate(scene.movers):
        reach = m.radius + scene.robot_radius
        for name, point in ends:
            clearance = float(np.linalg.norm(np.subtract(point, m.center))) - reach
            if clearance < D_SAFE:
                raise SceneError(f"movers[{i}].center: at t = 0 the mover is {clearance:.3g} mm "
                                 f"from {name}, must be at least d_safe = {D_SAFE:g} mm")


def scene_physics(scene: Scene, base: PhysicsParams | None = None) -> PhysicsParams:
    """The physics a scene implies: ``base`` (default :class:`PhysicsParams`) with the
    scene's ``limits`` as ``step_limit_lengths``/``budget_lengths`` where given and its
    ``noise.disturbance_D`` added to ``disturbance_d`` (a robustness study's own disturbance in
    ``base`` stacks on the scene's). The flow field and movers are not physics parameters: the
    simulator reads them from the scene (:func:`nanonav.world.flows.flow_record`,
    :func:`nanonav.world.movers.pack_movers`)."""
    base = PhysicsParams() if base is None else base
    lim = scene.limits
    return replace(
        base,
        step_limit_lengths=base.step_limit_lengths if lim.step_lengths is None
        else lim.step_lengths,
        budget_lengths=base.budget_lengths if lim.energy_lengths is None else lim.energy_lengths,
        disturbance_d=base.disturbance_d + scene.noise.disturbance_D,
    )
