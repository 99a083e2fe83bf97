"""One planner interface for every planner, classical or learned, and a registry by name.

A planner turns a :class:`~nanonav.world.scenes.Scene` into a :class:`PlanResult` (a geometric
polyline in mm). Classical plans are then *executed* under the same physics as the learned
agents (:mod:`nanonav.planners.execute`), so every planner is measured the same way; a
closed-loop (learned) planner already flies the robot while planning and hands its
:class:`Execution` over in ``PlanResult.info["execution"]``. :func:`solve` does either and
returns an :class:`Outcome`.

The CLI and the benchmark only ever call :func:`make_planner` and :func:`solve`, so no planner
is special-cased anywhere.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanonav.world.geometry import clearance, obstacle_distance, path_clearance
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene

#: The reasons a plan or an execution ends with (DESIGN.md).
REASONS = ("goal", "collision", "timeout", "energy", "no_path")


@dataclass(frozen=True)
class PlanResult:
    """What a planner returns (a fresh, immutable value per call).

    Attributes:
        planner: registry name of the planner.
        success: classical: a plan reaching the goal region was found; learned: the rollout
            reached the goal.
        reason: one of :data:`REASONS`.
        path: ``(n, 3)`` mm, from the start to the goal: the geometric polyline (learned
            planners: their rollout). On failure, whatever partial path the planner has (at
            least the start).
        planning_time_s: wall-clock time spent planning, s.
        nodes: A*: expanded nodes; RRT*: tree vertices; learned: decision steps.
        waypoints: vertices of ``path`` after merging collinear segments.
        info: planner specifics (resolution, iterations, first_solution_time_s, ...).
    """

    planner: str
    success: bool
    reason: str
    path: NDArray[np.float64]
    planning_time_s: float
    nodes: int
    waypoints: int
    info: Mapping[str, Any] = field(default_factory=dict)

    @property
    def length_mm(self) -> float:
        """Length of the geometric path, mm."""
        return path_length(self.path)


@dataclass(frozen=True)
class Execution:
    """A path as actually flown under the physics.

    Attributes:
        success: the robot reached the goal region.
        reason: one of :data:`REASONS` (``no_path`` when there was no plan to fly).
        trajectory: ``(m, 3)`` mm, one point per physics step, starting at the start.
        path_length_mm: length of ``trajectory``.
        steps: physics steps taken.
        energy_left: remaining energy, fraction of the budget.
        feasible_fraction: share of proposed actions that met the drive limit (PFR).
        near_fraction: share of steps ending closer than ``d_safe`` to an obstacle (CR; walls
            are not counted, as in the env's episode info).
        min_clearance_mm: smallest exact clearance of the flown trajectory.
    """

    success: bool
    reason: str
    trajectory: NDArray[np.float64]
    path_length_mm: float
    steps: int
    energy_left: float
    feasible_fraction: float
    near_fraction: float
    min_clearance_mm: float


def flight_execution(
    trajectory: NDArray[np.float64],
    reason: str,
    energy_left: float,
    feasible_count: int,
    scene: Scene,
    params: PhysicsParams,
) -> Execution:
    """The :class:`Execution` of a flown ``trajectory`` (``(m, 3)`` mm, from the start): every
    controller that flies the robot step by step (the tracker, greedy) reports through this, so
    their metrics are computed one way."""
    obstacles, size = scene.obstacles(), scene.size_array
    steps = len(trajectory) - 1
    near = obstacle_distance(trajectory[1:], obstacles) < params.d_safe if steps else np.zeros(0)
    return Execution(
        success=reason == "goal",
        reason=reason,
        trajectory=trajectory,
        path_length_mm=path_length(trajectory),
        steps=steps,
        energy_left=float(energy_left),
        feasible_fraction=feasible_count / steps if steps else 1.0,
        near_fraction=float(np.mean(near)) if steps else 0.0,
        min_clearance_mm=path_clearance(trajectory, obstacles, size),
    )


@dataclass(frozen=True)
class Outcome:
    """A plan and its execution."""

    plan: PlanResult
    execution: Execution


@runtime_checkable
class Planner(Protocol):
    """Anything with a name that plans a scene.

    ``closed_loop`` is True for learned planners: ``plan()`` already flies the robot and
    ``PlanResult.info["execution"]`` holds the :class:`Execution`. ``budget`` is a planner
    time budget in seconds (anytime planners use it; others may ignore it); ``seed`` makes
    every random choice reproducible.
    """

    name: str
    closed_loop: bool

    def plan(
        self, scene: Scene, *, seed: int | None = None, budget: float | None = None
    ) -> PlanResult: ...


# ------------------------------------------------------------------------- registry

PlannerFactory = Callable[..., Planner]
_REGISTRY: dict[str, PlannerFactory] = {}


def register_planner(name: str) -> Callable[[PlannerFactory], PlannerFactory]:
    """Decorator: make ``factory(**kwargs) -> Planner`` available as ``make_planner(name)``."""

    def deco(factory: PlannerFactory) -> PlannerFactory:
        _REGISTRY[name] = factory
        return factory

    return deco


def available_planners() -> list[str]:
    """Names of all registered planners, sorted."""
    return sorted(_REGISTRY)


def make_planner(name: str, **kwargs: Any) -> Planner:
    """Build the planner registered as ``name``; ``ValueError`` naming the choices otherwise."""
    if name not in _REGISTRY:
        raise ValueError(
            f"planner: unknown planner {name!r} (choose from {', '.join(available_planners())})"
        )
    return _REGISTRY[name](**kwargs)


# -------------------------------------------------------------------- path helpers


def path_length(path: ArrayLike) -> float:
    """Length (mm) of a polyline ``(n, 3)``; 0 for a single point."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=-1).sum())


def merge_collinear(path: ArrayLike, tol: float = 1e-9) -> NDArray[np.float64]:
    """The polyline without repeated points and without vertices where it runs straight on.

    A vertex is dropped when the turn there is below ``tol`` radians (relative cross product),
    so ``len(merge_collinear(p))`` is the paper's "number of nodes" of a path.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        return p.copy()
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.any(np.diff(p, axis=0) != 0.0, axis=-1)  # drop exact repeats
    p = p[keep]
    if len(p) < 3:
        return p.copy()
    out = [p[0]]
    for i in range(1, len(p) - 1):
        a = p[i] - out[-1]
        b = p[i + 1] - p[i]
        cross = np.linalg.norm(np.cross(a, b))
        if cross > tol * np.linalg.norm(a) * np.linalg.norm(b) or np.dot(a, b) < 0:
            out.append(p[i])
    out.append(p[-1])
    return np.array(out)


def count_waypoints(path: ArrayLike) -> int:
    """Vertices of ``path`` after merging collinear segments."""
    return len(merge_collinear(path))


# ---------------------------------------------------------------------------- solve


def solve(
    planner: Planner,
    scene: Scene,
    *,
    seed: int | None = None,
    physics: PhysicsParams | None = None,
    budget: float | None = None,
) -> Outcome:
    """Plan ``scene``, then execute the plan under ``physics`` (classical planners) or reuse the
    closed-loop rollout (learned planners).

    The execution noise draws from a child of ``seed`` (``SeedSequence(seed).spawn``), so the
    same seed gives the same plan and the same executed trajectory.
    """
    # Imported here: execute builds on this module.
    from nanonav.planners.execute import execute, failed_execution

    params = physics if physics is not None else PhysicsParams()
    result = planner.plan(scene, seed=seed, budget=budget)
    if planner.closed_loop:
        execution = result.info.get("execution")
        if not isinstance(execution, Execution):
            raise TypeError(
                f"planner {planner.name!r}: closed-loop plan() must put an Execution in "
                "info['execution']"
            )
        return Outcome(result, execution)
    if not result.success:
        return Outcome(result, failed_execution(scene, result.reason, params))
    exec_seed = np.random.SeedSequence(seed).spawn(1)[0]
    rng = np.random.default_rng(exec_seed)
    return Outcome(result, execute(result.path, scene, params=params, rng=rng))


# ----------------------------------------------------------- exact clearance checks


@numba.njit(cache=True)
def segment_clearance_kernel(a, b, centers, radii, box_min, box_max, size, stop):  # noqa: C901
    """Exact clearance (mm) of each segment a[i] -> b[i] to spheres, boxes and walls.

    The same quantity as ``min(segment_distance, segment_wall_clearance)`` of
    :mod:`nanonav.world.geometry` (tested against it), compiled because RRT* and the
    shortcut passes ask for a handful of segments at a time, where NumPy's per-call overhead
    dominates. A row stops early once its clearance is known to be below ``stop`` (then the value
    returned is some value below ``stop``); ``stop = -inf`` gives exact values throughout.
    An obstacle whose bounding box is farther from the segment's bounding box than the best
    distance so far is skipped (that gap is a lower bound on its distance).
    """
    n = a.shape[0]
    out = np.empty(n)
    lo = np.empty(3)
    hi = np.empty(3)
    d = np.empty(3)
    ts = np.empty(8)
    for i in range(n):
        best = np.inf
        for k in range(3):
            d[k] = b[i, k] - a[i, k]
            lo[k] = min(a[i, k], b[i, k])
            hi[k] = max(a[i, k], b[i, k])
            best = min(best, lo[k], size[k] - hi[k])  # walls: the cube is convex
        for s in range(radii.shape[0]):
            if best < stop:
                break
            r = radii[s]
            gap2 = 0.0
            for k in range(3):
                g = max(centers[s, k] - r - hi[k], lo[k] - centers[s, k] - r, 0.0)
                gap2 += g * g
            if gap2 >= best * best:
                continue
            dd = 0.0
            dot = 0.0
            for k in range(3):
                dd += d[k] * d[k]
                dot += (centers[s, k] - a[i, k]) * d[k]
            t = min(max(dot / dd, 0.0), 1.0) if dd > 0.0 else 0.0
            q2 = 0.0
            for k in range(3):
                e = a[i, k] + t * d[k] - centers[s, k]
                q2 += e * e
            best = min(best, max(math.sqrt(q2) - r, 0.0))
        for m in range(box_min.shape[0]):
            if best < stop:
                break
            gap2 = 0.0
            for k in range(3):
                g = max(box_min[m, k] - hi[k], lo[k] - box_max[m, k], 0.0)
                gap2 += g * g
            if gap2 >= best * best:
                continue
            # The squared distance along the segment is convex and piecewise quadratic, with
            # pieces that change where the segment crosses a slab plane: split [0, 1] there and
            # minimise each piece in closed form.
            nt = 2
            ts[0] = 0.0
            ts[1] = 1.0
            for k in range(3):
                if d[k] != 0.0:
                    for plane in (box_min[m, k], box_max[m, k]):
                        t = (plane - a[i, k]) / d[k]
                        if 0.0 < t < 1.0:
                            ts[nt] = t
                            nt += 1
            for u in range(1, nt):  # insertion sort of at most 8 values
                x = ts[u]
                v = u - 1
                while v >= 0 and ts[v] > x:
                    ts[v + 1] = ts[v]
                    v -= 1
                ts[v + 1] = x
            f_min = np.inf
            for j in range(nt - 1):
                t0 = ts[j]
                t1 = ts[j + 1]
                mid = 0.5 * (t0 + t1)
                qa = 0.0
                qb = 0.0
                for k in range(3):
                    x = a[i, k] + mid * d[k]
                    if x < box_min[m, k]:
                        qa += d[k] * d[k]
                        qb += d[k] * (a[i, k] - box_min[m, k])
                    elif x > box_max[m, k]:
                        qa += d[k] * d[k]
                        qb += d[k] * (a[i, k] - box_max[m, k])
                t = min(max(-qb / qa, t0), t1) if qa > 0.0 else t0
                f = 0.0
                for k in range(3):
                    x = a[i, k] + t * d[k]
                    g = max(box_min[m, k] - x, x - box_max[m, k], 0.0)
                    f += g * g
                f_min = min(f_min, f)
            best = min(best, math.sqrt(f_min))
        out[i] = best
    return out


def warm_up() -> None:
    """Load (or compile) the clearance kernel once, outside any timed planning."""
    one = np.zeros((1, 3))
    segment_clearance_kernel(one, one + 1.0, np.zeros((1, 3)), np.ones(1), np.zeros((1, 3)),
                              np.ones((1, 3)), np.full(3, 10.0), -np.inf)


class ClearanceChecker:
    """Exact continuous clearance tests for one scene (built per plan call, never cached).

    A segment is *clear* when its exact distance to every obstacle and to the walls is at least
    ``clearance`` mm: the quantity of :func:`~nanonav.world.geometry.segment_distance` and
    :func:`~nanonav.world.geometry.segment_wall_clearance`, computed by a compiled kernel with
    a bounding-box broad phase (planners query a few segments at a time). Final paths are
    verified again with the world's own :func:`~nanonav.world.geometry.path_clearance`.
    """

    #: Relative slack so that a path accepted here also passes ``path_clearance >= clearance``
    #: after rounding.
    EPS = 1e-9

    def __init__(self, scene: Scene, clearance: float):
        self.obstacles = scene.obstacles()
        self.size = scene.size_array
        self.clearance = float(clearance)
        o = self.obstacles
        self._arrays = tuple(
            np.ascontiguousarray(x, dtype=np.float64)
            for x in (o.centers, o.radii, o.box_min, o.box_max, self.size)
        )

    @property
    def arrays(self) -> tuple[NDArray[np.float64], ...]:
        """(centres, radii, box_min, box_max, size) as contiguous float64 arrays, the argument
        tuple of :func:`segment_clearance_kernel` for compiled callers."""
        return self._arrays

    def _kernel(self, p0: ArrayLike, p1: ArrayLike, stop: float) -> NDArray[np.float64]:
        a = np.ascontiguousarray(np.asarray(p0, dtype=np.float64).reshape(-1, 3))
        b = np.ascontiguousarray(np.asarray(p1, dtype=np.float64).reshape(-1, 3))
        if a.shape != b.shape:
            raise ValueError(f"segments: p0 {a.shape} and p1 {b.shape} must have equal shapes")
        return segment_clearance_kernel(a, b, *self._arrays, stop)

    def segment_clearance(self, p0: ArrayLike, p1: ArrayLike) -> NDArray[np.float64]:
        """Exact clearance (mm) of each segment to obstacles and walls, ``(N,)``."""
        return self._kernel(p0, p1, -np.inf)

    def segments_clear(self, p0: ArrayLike, p1: ArrayLike) -> NDArray[np.bool_]:
        """Whether each segment p0 -> p1 keeps ``clearance`` from obstacles and walls."""
        threshold = self.clearance * (1.0 + self.EPS) + self.EPS
        return self._kernel(p0, p1, threshold) >= threshold

    def point_clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Exact clearance (mm) of points to obstacles and walls."""
        return clearance(np.asarray(points, dtype=np.float64).reshape(-1, 3), self.obstacles,
                         self.size)

    def path_ok(self, path: ArrayLike) -> bool:
        """Whether the polyline keeps ``clearance``, by the world's reference test."""
        p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
        return bool(path_clearance(p, self.obstacles, self.size) >= self.clearance)


def shortcut(path: ArrayLike, checker: ClearanceChecker, window: int = 256) -> NDArray[np.float64]:
    """Greedy line-of-sight shortcut: from each kept vertex jump to the farthest later vertex
    (within ``window``) joined by a clear segment. Every new segment is checked exactly; a
    segment of the input is kept as it is when nothing longer is clear."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(p) < 3:
        return p.copy()
    out = [0]
    i = 0
    n = len(p)
    while i < n - 1:
        j_hi = min(n, i + 1 + window)
        ok = checker.segments_clear(np.broadcast_to(p[i], (j_hi - i - 1, 3)), p[i + 1 : j_hi])
        good = np.flatnonzero(ok)
        i = i + 1 + int(good[-1]) if len(good) else i + 1
        out.append(i)
    return p[out]


#: Corner-cut depths tried at once, as fractions of each adjacent segment (the largest clear one
#: wins). At most 1/2, so the cuts at two neighbouring vertices never overlap.
_CUT_DEPTHS = np.array([0.5, 0.3, 0.15, 0.07, 0.03])


def cut_corners(path: ArrayLike, checker: ClearanceChecker) -> NDArray[np.float64]:
    """Replace each interior vertex v (neighbours a, b) by the two points
    ``p = v + s (a - v)``, ``q = v + s (b - v)`` with the deepest cut ``s`` whose segment p -> q
    is clear; a vertex with no clear cut stays.

    ``|p - q| < |p - v| + |v - q|``, so every cut shortens the path, and the pieces a -> p and
    q -> b lie on segments that were already clear. Repeated cuts pull a path taut around the
    obstacles it bends round, which moving vertices towards their chords cannot do once a vertex
    touches the clearance boundary.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(p) < 3:
        return p.copy()
    a, v, b = p[:-2], p[1:-1], p[2:]
    s = _CUT_DEPTHS[None, :, None]
    pa = v[:, None] + s * (a - v)[:, None]
    qb = v[:, None] + s * (b - v)[:, None]
    ok = checker.segments_clear(pa.reshape(-1, 3), qb.reshape(-1, 3)).reshape(len(v), -1)
    out = [p[:1]]
    for i in range(len(v)):
        good = np.flatnonzero(ok[i])
        out.append(np.stack([pa[i, good[0]], qb[i, good[0]]]) if len(good) else v[i : i + 1])
    out.append(p[-1:])
    return np.concatenate(out)


def smooth_path(
    path: ArrayLike, checker: ClearanceChecker, rounds: int = 8, tol: float = 1e-4
) -> NDArray[np.float64]:
    """Shortcut, then alternate corner cutting and shortcutting until a round shortens the path
    by less than ``tol`` (relative) or ``rounds`` are done. Every new segment is exact-checked,
    so a clear input stays clear."""
    p = shortcut(path, checker)
    length = path_length(p)
    for _ in range(rounds):
        q = shortcut(cut_corners(p, checker), checker)
        new = path_length(q)
        if new >= length:
            break
        p, improved = q, (length - new) / max(length, 1e-300)
        length = new
        if improved < tol:
            break
    return p
