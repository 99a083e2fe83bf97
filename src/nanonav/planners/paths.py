"""Path helpers for geometric planners: exact clearance checks, shortcutting and smoothing,
waypoint counts. (The length of a path is :func:`nanonav.world.geometry.path_length`.)"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanonav.world import kernels
from nanonav.world.geometry import clearance, path_clearance, path_length
from nanonav.world.scenes import Scene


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


def count_waypoints(path: ArrayLike, tol: float = 1e-9) -> int:
    """Vertices of ``path`` after merging collinear segments (the paper's "number of nodes"),
    vectorised: flown trajectories have thousands of points.

    Each interior vertex of the de-duplicated path counts when the path turns there (relative
    cross product above ``tol``) or reverses; plus the two ends. This equals
    ``len(merge_collinear(path))`` except where a run of turns each below ``tol`` adds up to
    more than it (merge_collinear measures from the last kept vertex).
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        return 0
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.any(np.diff(p, axis=0) != 0.0, axis=-1)  # drop exact repeats
    p = p[keep]
    if len(p) < 3:
        return len(p)
    a, b = np.diff(p, axis=0)[:-1], np.diff(p, axis=0)[1:]
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    scale = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    turn = (cross > tol * scale) | (np.einsum("ij,ij->i", a, b) < 0)
    return int(turn.sum()) + 2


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
        tuple of :func:`nanonav.world.kernels.segment_clearance_kernel` for compiled callers."""
        return self._arrays

    def _kernel(self, p0: ArrayLike, p1: ArrayLike, stop: float) -> NDArray[np.float64]:
        a = np.ascontiguousarray(np.asarray(p0, dtype=np.float64).reshape(-1, 3))
        b = np.ascontiguousarray(np.asarray(p1, dtype=np.float64).reshape(-1, 3))
        if a.shape != b.shape:
            raise ValueError(f"segments: p0 {a.shape} and p1 {b.shape} must have equal shapes")
        return kernels.segment_clearance_kernel(a, b, *self._arrays, stop)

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
