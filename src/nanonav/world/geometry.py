"""Obstacle geometry: distances, exact segment tests, ray casting and occupancy grids.

Everything here works on many points, segments or rays at once. Lengths are in mm.

Obstacles are held as arrays (:class:`Obstacles`): spheres (centres, radii) and axis-aligned
boxes (min and max corners). Arrays may carry a leading batch axis, one obstacle set per robot
(``centers`` of shape ``(N, S, 3)``); sets of different sizes are padded with *far-away*
obstacles (see :func:`pack_obstacles`) so that every kernel is a plain broadcast with no masks.
A point ``(N, 3)`` broadcasts against an unbatched set ``(S, 3)`` or a batched one ``(N, S, 3)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Coordinate of padding obstacles: far outside any workspace, so they never win a minimum.
FAR = 1.0e9


@dataclass(frozen=True)
class Obstacles:
    """Sphere and axis-aligned box obstacles as arrays (mm).

    Attributes:
        centers: sphere centres, ``(S, 3)`` or batched ``(N, S, 3)``.
        radii: sphere radii, ``(S,)`` or ``(N, S)``.
        box_min: lower box corners, ``(B, 3)`` or ``(N, B, 3)``.
        box_max: upper box corners, ``(B, 3)`` or ``(N, B, 3)``.
    """

    centers: FloatArray
    radii: FloatArray
    box_min: FloatArray
    box_max: FloatArray

    @staticmethod
    def build(
        centers: ArrayLike = (),
        radii: ArrayLike = (),
        box_min: ArrayLike = (),
        box_max: ArrayLike = (),
    ) -> Obstacles:
        """Make an unbatched set from sequences (empty sequences give no obstacles)."""
        c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        r = np.asarray(radii, dtype=np.float64).reshape(-1)
        lo = np.asarray(box_min, dtype=np.float64).reshape(-1, 3)
        hi = np.asarray(box_max, dtype=np.float64).reshape(-1, 3)
        if len(c) != len(r) or len(lo) != len(hi):
            raise ValueError("Obstacles.build: centers/radii and box_min/box_max must pair up")
        return Obstacles(c, r, lo, hi)

    @property
    def n_spheres(self) -> int:
        return self.radii.shape[-1]

    @property
    def n_boxes(self) -> int:
        return self.box_min.shape[-2]

    @property
    def batched(self) -> bool:
        return self.radii.ndim == 2

    def select(self, index: ArrayLike) -> Obstacles:
        """Rows of a batched set (for example the robots still running)."""
        if not self.batched:
            return self
        return Obstacles(
            self.centers[index], self.radii[index], self.box_min[index], self.box_max[index]
        )


def pack_obstacles(sets: Sequence[Obstacles], n_spheres: int = 0, n_boxes: int = 0) -> Obstacles:
    """Stack unbatched sets into one batched set, padding with far-away obstacles.

    ``n_spheres``/``n_boxes`` give a minimum padded count (useful to keep shapes fixed while
    scenes change); the result holds at least as many as the largest set.
    """
    s = max([n_spheres, *(o.n_spheres for o in sets)])
    b = max([n_boxes, *(o.n_boxes for o in sets)])
    n = len(sets)
    centers = np.full((n, s, 3), FAR)
    radii = np.zeros((n, s))
    box_min = np.full((n, b, 3), FAR)
    box_max = np.full((n, b, 3), FAR)
    for i, o in enumerate(sets):
        centers[i, : o.n_spheres] = o.centers
        radii[i, : o.n_spheres] = o.radii
        box_min[i, : o.n_boxes] = o.box_min
        box_max[i, : o.n_boxes] = o.box_max
    return Obstacles(centers, radii, box_min, box_max)


#: Near-zero direction components overflow divisions to +-inf, which the kernels handle by
#: design (an axis that moves less than ~1e-300 mm is stationary); the warning is noise.
_QUIET = np.errstate(over="ignore")


def random_perpendicular(direction: ArrayLike, rng: np.random.Generator,
                         tries: int = 1000) -> FloatArray | None:
    """A random unit vector perpendicular to ``direction``: a standard normal draw with its
    component along ``direction`` removed, drawn again while that leaves (almost) nothing;
    None if ``tries`` draws all did."""
    d = np.asarray(direction, dtype=np.float64)
    unit = d / np.linalg.norm(d)
    for _ in range(tries):
        v = rng.standard_normal(3)
        v -= np.dot(v, unit) * unit
        n = np.linalg.norm(v)
        if n > 1e-6:
            return v / n
    return None  # pragma: no cover - 1000 draws along one line


def rounded(v: ArrayLike, digits: int = 6) -> tuple[float, float, float]:
    """A 3-vector as a tuple of floats rounded to ``digits`` decimals (what a scene file keeps
    of a drawn point or velocity)."""
    x, y, z = (round(float(c), digits) for c in np.asarray(v).reshape(3))
    return (x, y, z)


def _as_points(points: ArrayLike) -> FloatArray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[-1] != 3:
        raise ValueError(f"points: expected shape (N, 3), got {p.shape}")
    return p


def _batch(arr: FloatArray, ndim_single: int) -> FloatArray:
    """Give an obstacle array a leading (broadcastable) batch axis."""
    return arr[None] if arr.ndim == ndim_single else arr


def _axes(arr: FloatArray) -> list[FloatArray]:
    """Per-axis views of an obstacle array ``(..., K, 3)`` as contiguous ``(..., K)`` arrays.

    The broad phases work axis by axis on ``(N, K)`` arrays: NumPy reduces a length-3 last
    axis slowly, and three plain passes are several times faster.
    """
    return [np.ascontiguousarray(arr[..., k]) for k in range(3)]


# --------------------------------------------------------------------------- distances


def sphere_distance(points: ArrayLike, obstacles: Obstacles) -> FloatArray:
    """Signed distance (mm) from each point to each sphere surface, ``(N, S)``."""
    p = _as_points(points)[:, None, :]
    c = _batch(obstacles.centers, 2)
    r = _batch(obstacles.radii, 1)
    return np.linalg.norm(p - c, axis=-1) - r


def box_distance(points: ArrayLike, obstacles: Obstacles) -> FloatArray:
    """Signed distance (mm) from each point to each box surface, ``(N, B)``.

    Negative inside: minus the distance to the nearest face.
    """
    p = _as_points(points)[:, None, :]
    lo = _batch(obstacles.box_min, 2)
    hi = _batch(obstacles.box_max, 2)
    q = np.maximum(lo - p, p - hi)  # per-axis distance outside (negative inside the slab)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside


def obstacle_distance(points: ArrayLike, obstacles: Obstacles) -> FloatArray:
    """Signed distance (mm) from each point to the nearest obstacle surface, ``(N,)``.

    ``inf`` where there are no obstacles.
    """
    p = _as_points(points)
    d = np.full(len(p), np.inf)
    if obstacles.n_spheres:
        d = np.minimum(d, sphere_distance(p, obstacles).min(axis=-1))
    if obstacles.n_boxes:
        d = np.minimum(d, box_distance(p, obstacles).min(axis=-1))
    return d


def wall_distance(points: ArrayLike, size: ArrayLike) -> FloatArray:
    """Signed distance (mm) from each point to the workspace walls; positive inside [0, L]^3."""
    p = _as_points(points)
    s = np.asarray(size, dtype=np.float64)
    return np.minimum(p, s - p).min(axis=-1)


def clearance(points: ArrayLike, obstacles: Obstacles, size: ArrayLike) -> FloatArray:
    """Distance (mm) to the nearest obstacle or wall, ``(N,)``; negative when inside either."""
    return np.minimum(obstacle_distance(points, obstacles), wall_distance(points, size))


# ------------------------------------------------------------------------- segments


@_QUIET
def _segment_sphere_offsets(a: FloatArray, d: FloatArray, obstacles: Obstacles) -> FloatArray:
    """Squared distance from segments a + t d, t in [0, 1], to each sphere centre, ``(N, S)``."""
    cs = _axes(_batch(obstacles.centers, 2))
    rel = [cs[k] - a[:, k, None] for k in range(3)]  # centre - start, per axis
    dd = np.einsum("nk,nk->n", d, d)
    proj = rel[0] * d[:, 0, None] + rel[1] * d[:, 1, None] + rel[2] * d[:, 2, None]
    t = np.clip(proj / np.where(dd > 0.0, dd, 1.0)[:, None], 0.0, 1.0)
    off2 = np.zeros(t.shape)
    for k in range(3):
        off = t * d[:, k, None] - rel[k]
        off2 += off * off
    return off2


def _segment_sphere_distance(a: FloatArray, d: FloatArray, obstacles: Obstacles) -> FloatArray:
    """Unsigned distance from segments a + t d, t in [0, 1], to each sphere, ``(N, S)``."""
    r = _batch(obstacles.radii, 1)
    return np.maximum(np.sqrt(_segment_sphere_offsets(a, d, obstacles)) - r, 0.0)


@_QUIET
def _segment_box_exact(
    a: FloatArray, d: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Exact unsigned distance from segments a + t d, t in [0, 1], to boxes, and whether each
    segment touches its box. All arguments ``(..., 3)``, broadcast against each other.

    Why it is exact: the squared distance f(t) = sum_k h_k(t)^2, with h_k the per-axis gap
    outside the slab [lo_k, hi_k], is convex and C1, and its derivative is the nondecreasing
    piecewise-linear g(t) = sum_k 2 d_k^2 (min(t - tau1_k, 0) + max(t - tau2_k, 0)), where
    [tau1_k, tau2_k] is the time the segment spends inside slab k. Evaluating g at t = 0, 1 and
    the (clipped) slab crossings brackets its root between two neighbouring knots, where g is
    linear, so the minimiser has a closed form. The touch test is the slab test on the same
    crossing times, so a box of any thinness crossed at any speed reads as a hit (distance 0).
    """
    shape = np.broadcast_shapes(a.shape, d.shape, lo.shape, hi.shape)[:-1]
    tau1, tau2, weight = [], [], []
    t_enter = np.zeros(shape)
    t_exit = np.ones(shape)
    for k in range(3):
        ak, dk, lk, hk = a[..., k], d[..., k], lo[..., k], hi[..., k]
        step = np.where(dk != 0.0, dk, 1.0)
        t_a = (lk - ak) / step
        t_b = (hk - ak) / step
        # An axis whose crossing times overflow moves too little to matter: stationary.
        moving = (dk != 0.0) & np.isfinite(t_a) & np.isfinite(t_b)
        inside = (ak >= lk) & (ak <= hk)
        # A stationary axis is inside its slab for all t or for none.
        t1 = np.where(moving, np.minimum(t_a, t_b), np.where(inside, -np.inf, np.inf))
        t2 = np.where(moving, np.maximum(t_a, t_b), np.where(inside, np.inf, -np.inf))
        t_enter = np.maximum(t_enter, t1)
        t_exit = np.minimum(t_exit, t2)
        # For the slope a stationary axis contributes nothing: its gap is constant.
        tau1.append(np.where(moving, t1, -np.inf)[..., None])
        tau2.append(np.where(moving, t2, np.inf)[..., None])
        weight.append((dk * dk)[..., None])
    hit = t_enter <= t_exit

    knots = np.concatenate(
        [np.zeros((*shape, 1)), np.ones((*shape, 1))]
        + [np.broadcast_to(np.clip(t, 0.0, 1.0), (*shape, 1)) for t in tau1 + tau2],
        axis=-1,
    )  # (..., 8)
    slope = np.zeros(knots.shape)  # g / 2 at each knot
    for t1, t2, w in zip(tau1, tau2, weight, strict=True):
        slope += w * (np.minimum(knots - t1, 0.0) + np.maximum(knots - t2, 0.0))
    falling = slope <= 0.0
    i_left = np.where(falling, knots, -np.inf).argmax(axis=-1)[..., None]
    i_right = np.where(falling, np.inf, knots).argmin(axis=-1)[..., None]
    t_l = np.take_along_axis(knots, i_left, -1)[..., 0]
    t_r = np.take_along_axis(knots, i_right, -1)[..., 0]
    g_l = np.take_along_axis(slope, i_left, -1)[..., 0]
    g_r = np.take_along_axis(slope, i_right, -1)[..., 0]
    any_fall = falling[..., 0]  # g is nondecreasing and knot 0 is t = 0
    any_rise = ~falling[..., 1]  # knot 1 is t = 1
    both = any_fall & any_rise
    root = t_l - g_l * (t_r - t_l) / np.where(both, g_r - g_l, 1.0)
    t_star = np.where(~any_fall, 0.0, np.where(~any_rise, 1.0, np.clip(root, t_l, t_r)))
    dist2 = np.zeros(shape)
    for k in range(3):
        x = a[..., k] + t_star * d[..., k]
        gap = np.maximum(np.maximum(lo[..., k] - x, x - hi[..., k]), 0.0)
        dist2 += gap * gap
    return np.where(hit, 0.0, np.sqrt(dist2)), hit


def _segment_box_distance(a: FloatArray, d: FloatArray, obstacles: Obstacles) -> FloatArray:
    """Exact unsigned distance from segments a + t d, t in [0, 1], to each box, ``(N, B)``."""
    lo = _batch(obstacles.box_min, 2)
    hi = _batch(obstacles.box_max, 2)
    return _segment_box_exact(a[:, None, :], d[:, None, :], lo, hi)[0]


@_QUIET
def _segment_box_min(a: FloatArray, d: FloatArray, obstacles: Obstacles, bound: FloatArray):
    """Exact distance from each segment to its nearest box, ``(N,)``, or ``bound`` when no box
    is nearer than it.

    A broad phase keeps the exact kernel off boxes that cannot be nearest: the gap between the
    segment's bounding box and a box is a lower bound, and the distance from the segment's point
    nearest the box centre is an upper bound. Only pairs whose lower bound does not exceed the
    row's best upper bound (or ``bound``, e.g. the nearest sphere) go to the exact kernel.
    """
    n = len(a)
    lo = _batch(obstacles.box_min, 2)
    hi = _batch(obstacles.box_max, 2)
    los, his = _axes(lo), _axes(hi)
    b = a + d
    lower2 = 0.0
    dot = 0.0
    for k in range(3):
        ak, bk = a[:, k, None], b[:, k, None]
        g = np.maximum(np.maximum(los[k] - np.maximum(ak, bk), np.minimum(ak, bk) - his[k]), 0.0)
        lower2 = lower2 + g * g
        dot = dot + (0.5 * (los[k] + his[k]) - ak) * d[:, k, None]
    dd = np.einsum("nk,nk->n", d, d)
    t = np.clip(dot / np.where(dd > 0.0, dd, 1.0)[:, None], 0.0, 1.0)
    upper2 = 0.0
    for k in range(3):
        x = a[:, k, None] + t * d[:, k, None]
        g = np.maximum(np.maximum(los[k] - x, x - his[k]), 0.0)
        upper2 = upper2 + g * g
    best = np.minimum(bound, np.sqrt(np.min(upper2, axis=-1)))
    # The slack only admits more pairs (it guards the bounds' last-bit rounding).
    limit = best * (1.0 + 1e-9) + 1e-12
    rows, cols = np.nonzero(lower2 <= (limit * limit)[:, None])
    dist, _ = _segment_box_exact(
        a[rows],
        d[rows],
        np.broadcast_to(lo, (n, *lo.shape[1:]))[rows, cols],
        np.broadcast_to(hi, (n, *hi.shape[1:]))[rows, cols],
    )
    dense = np.full(np.shape(lower2), np.inf)
    dense[rows, cols] = dist
    return np.minimum(dense.min(axis=-1), best)


def segment_distance(p0: ArrayLike, p1: ArrayLike, obstacles: Obstacles) -> FloatArray:
    """Exact distance (mm) from each segment p0->p1 to the nearest obstacle, ``(N,)``.

    Zero when a segment touches or crosses an obstacle (however thin); ``inf`` with no
    obstacles.
    """
    a = _as_points(p0)
    d = _as_points(p1) - a
    out = np.full(len(a), np.inf)
    if obstacles.n_spheres:
        out = np.minimum(out, _segment_sphere_distance(a, d, obstacles).min(axis=-1))
    if obstacles.n_boxes and len(a):
        out = _segment_box_min(a, d, obstacles, out)
    return out


@_QUIET
def segment_intersects(p0: ArrayLike, p1: ArrayLike, obstacles: Obstacles) -> NDArray[np.bool_]:
    """Whether each segment p0->p1 touches or crosses an obstacle, ``(N,)``.

    The same verdict as ``segment_distance(...) == 0`` but cheaper (no distances) and immune to
    rounding: the sphere test compares squared distances, the box test is the slab test, so a
    thin box is never tunnelled through at any speed.
    """
    a = _as_points(p0)
    d = _as_points(p1) - a
    hit = np.zeros(len(a), dtype=bool)
    if obstacles.n_spheres:
        r = _batch(obstacles.radii, 1)
        hit |= (_segment_sphere_offsets(a, d, obstacles) <= r * r).any(axis=-1)
    if obstacles.n_boxes:
        los, his = _axes(_batch(obstacles.box_min, 2)), _axes(_batch(obstacles.box_max, 2))
        t_in = np.zeros(los[0].shape[-1])
        t_out = np.ones(los[0].shape[-1])
        for k in range(3):
            ak, dk = a[:, k, None], d[:, k, None]
            moving = dk != 0.0
            step = np.where(moving, dk, 1.0)
            t_a = (los[k] - ak) / step
            t_b = (his[k] - ak) / step
            inside = (ak >= los[k]) & (ak <= his[k])
            # A stationary axis admits all t (inside its slab) or none (an empty interval).
            enter = np.where(moving, np.minimum(t_a, t_b), np.where(inside, 0.0, 2.0))
            leave = np.where(moving, np.maximum(t_a, t_b), np.where(inside, 1.0, -1.0))
            t_in = np.maximum(t_in, enter)
            t_out = np.minimum(t_out, leave)
        hit |= (t_in <= t_out).any(axis=-1)
    return hit


def segment_wall_clearance(p0: ArrayLike, p1: ArrayLike, size: ArrayLike) -> FloatArray:
    """Smallest signed wall distance (mm) along each segment (the cube is convex: endpoints)."""
    return np.minimum(wall_distance(p0, size), wall_distance(p1, size))


def segment_hits(
    p0: ArrayLike,
    p1: ArrayLike,
    obstacles: Obstacles,
    size: ArrayLike | None = None,
    margin: float = 0.0,
) -> NDArray[np.bool_]:
    """Whether each segment comes within ``margin`` (mm) of an obstacle or, given ``size``,
    closer than ``margin`` to the workspace walls.

    ``margin=0`` is the exact contact test of the physics: touching an obstacle counts, and so
    does leaving the workspace (touching a wall from inside does not).
    """
    if not margin >= 0.0:
        raise ValueError(f"margin: must be >= 0 mm, got {margin}")
    if margin == 0.0:
        hit = segment_intersects(p0, p1, obstacles)
    else:
        hit = segment_distance(p0, p1, obstacles) <= margin
    if size is not None:
        hit |= segment_wall_clearance(p0, p1, size) < margin
    return hit


def path_length(path: ArrayLike) -> float:
    """Length (mm) of a polyline ``(n, 3)``; 0 for a single point."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=-1).sum())


def path_clearance(path: ArrayLike, obstacles: Obstacles, size: ArrayLike) -> float:
    """Smallest exact distance (mm) between a polyline ``(n, 3)`` and any obstacle or wall
    (obstacle distances are unsigned, so a path through an obstacle reads 0; a path leaving the
    workspace reads negative)."""
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        raise ValueError("path: must hold at least one point")
    if len(pts) == 1:
        return float(clearance(pts, obstacles, size)[0])
    seg = segment_distance(pts[:-1], pts[1:], obstacles)
    wall = segment_wall_clearance(pts[:-1], pts[1:], size)
    return float(min(seg.min(), wall.min()))


# ------------------------------------------------------------------------------ rays


@_QUIET
def ray_cast(
    origins: ArrayLike,
    directions: ArrayLike,
    obstacles: Obstacles,
    size: ArrayLike,
    max_range: float,
) -> FloatArray:
    """Distance (mm) along each ray to the first obstacle surface or wall, clipped at
    ``max_range``; zero for an origin inside an obstacle or outside the workspace.

    Args:
        origins: ``(N, 3)`` ray origins.
        directions: unit directions, ``(R, 3)`` shared by all origins or ``(N, R, 3)``.
        obstacles: unbatched or batched (one set per origin).
        size: workspace extent, ``(3,)`` or ``(N, 3)``.
        max_range: sensing range in mm.

    Returns:
        ``(N, R)`` distances.
    """
    if not max_range > 0:
        raise ValueError(f"max_range: must be > 0 mm, got {max_range}")
    o = _as_points(origins)
    u = np.asarray(directions, dtype=np.float64)
    u = np.broadcast_to(u if u.ndim == 3 else u[None], (len(o), u.shape[-2], 3))
    s = np.broadcast_to(np.asarray(size, dtype=np.float64), (len(o), 3))
    # Walls: exit distance of the cube along each axis.
    with np.errstate(divide="ignore", invalid="ignore"):
        to_wall = np.where(
            u > 0, (s[:, None, :] - o[:, None, :]) / u, np.where(u < 0, -o[:, None, :] / u, np.inf)
        )
    best = np.minimum(to_wall.min(axis=-1), max_range)
    best = np.where(wall_distance(o, s)[:, None] < 0.0, 0.0, best)
    if obstacles.n_spheres:
        c = _batch(obstacles.centers, 2)[:, None]  # (1|N, 1, S, 3)
        r = _batch(obstacles.radii, 1)[:, None]  # (1|N, 1, S)
        oc = o[:, None, None, :] - c  # (N, 1, S, 3)
        b = np.einsum("nrk,nrsk->nrs", u, np.broadcast_to(oc, (len(o), u.shape[1], *oc.shape[2:])))
        cc = (oc * oc).sum(-1) - r * r  # (N, 1, S) > 0 outside
        disc = b * b - cc
        with np.errstate(invalid="ignore"):
            t = -b - np.sqrt(np.where(disc >= 0, disc, 0.0))
        hit = (disc >= 0) & (t >= 0)
        t = np.where(cc <= 0, 0.0, np.where(hit, t, np.inf))
        best = np.minimum(best, t.min(axis=-1))
    if obstacles.n_boxes:
        lo = _batch(obstacles.box_min, 2)[:, None]  # (1|N, 1, B, 3)
        hi = _batch(obstacles.box_max, 2)[:, None]
        u4 = u[:, :, None, :]
        o4 = o[:, None, None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / u4
            ta = (lo - o4) * inv
            tb = (hi - o4) * inv
        # A zero direction component gives nan for an origin on the slab plane; treat parallel
        # rays by whether the origin lies within the slab.
        par = u4 == 0.0
        inside_slab = (o4 >= lo) & (o4 <= hi)
        tmin_k = np.where(par, np.where(inside_slab, -np.inf, np.inf), np.minimum(ta, tb))
        tmax_k = np.where(par, np.where(inside_slab, np.inf, -np.inf), np.maximum(ta, tb))
        t_enter = tmin_k.max(axis=-1)
        t_exit = tmax_k.min(axis=-1)
        hit = (t_enter <= t_exit) & (t_exit >= 0)
        t = np.where(hit, np.maximum(t_enter, 0.0), np.inf)
        best = np.minimum(best, t.min(axis=-1))
    return best


def fibonacci_directions(n: int) -> FloatArray:
    """``n`` unit vectors spread evenly over the sphere (Fibonacci lattice), ``(n, 3)``."""
    if n < 0:
        raise ValueError(f"n: must be >= 0 directions, got {n}")
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


# -------------------------------------------------------------------- occupancy grid


@dataclass(frozen=True)
class OccupancyGrid:
    """Boolean voxel grid of blocked nodes. Node ``(i, j, k)`` sits at ``resolution * (i, j, k)``
    mm; a node is blocked when it lies closer than ``inflation`` to an obstacle or a wall."""

    blocked: NDArray[np.bool_]
    resolution: float
    inflation: float

    def index(self, points: ArrayLike) -> NDArray[np.int64]:
        """Nearest node index of each point, clipped to the grid, ``(N, 3)``."""
        idx = np.rint(np.asarray(points, dtype=np.float64) / self.resolution).astype(np.int64)
        return np.clip(idx, 0, np.array(self.blocked.shape) - 1)

    def position(self, index: ArrayLike) -> FloatArray:
        """Coordinates (mm) of node indices ``(N, 3)``."""
        return np.asarray(index, dtype=np.float64) * self.resolution


def occupancy_grid(
    obstacles: Obstacles, size: ArrayLike, resolution: float, inflation: float = 0.0
) -> OccupancyGrid:
    """Voxelise an unbatched obstacle set, each obstacle and the walls grown by ``inflation``.

    Nodes at ``0, res, 2 res, ...`` up to ``L`` on each axis. Only the nodes inside each
    obstacle's inflated bounding box are evaluated, so the cost scales with obstacle volume.
    """
    if not (np.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution: must be a finite number > 0 mm, got {resolution}")
    if not (np.isfinite(inflation) and inflation >= 0):
        raise ValueError(f"inflation: must be a finite number >= 0 mm, got {inflation}")
    if obstacles.batched:
        raise ValueError("obstacles: occupancy_grid takes one (unbatched) obstacle set")
    s = np.broadcast_to(np.asarray(size, dtype=np.float64), (3,))
    shape = tuple(int(np.floor(x / resolution + 1e-9)) + 1 for x in s)
    blocked = np.zeros(shape, dtype=bool)
    axes = [np.arange(n) * resolution for n in shape]
    # Walls.
    for k, ax in enumerate(axes):
        bad = (ax < inflation) | (s[k] - ax < inflation)
        sl = [slice(None)] * 3
        sl[k] = bad
        blocked[tuple(sl)] = True

    def window(lo: FloatArray, hi: FloatArray) -> tuple[slice, ...] | None:
        i0 = np.maximum(np.ceil((lo - inflation) / resolution - 1e-9).astype(int), 0)
        i1 = np.minimum(np.floor((hi + inflation) / resolution + 1e-9).astype(int) + 1, shape)
        if np.any(i1 <= i0):
            return None
        return tuple(slice(a, b) for a, b in zip(i0, i1, strict=True))

    for c, r in zip(obstacles.centers, obstacles.radii, strict=True):
        w = window(c - r, c + r)
        if w is None:
            continue
        gx, gy, gz = (axes[k][w[k]] for k in range(3))
        d2 = (
            (gx[:, None, None] - c[0]) ** 2
            + (gy[None, :, None] - c[1]) ** 2
            + (gz[None, None, :] - c[2]) ** 2
        )
        blocked[w] |= d2 < (r + inflation) ** 2
    for lo, hi in zip(obstacles.box_min, obstacles.box_max, strict=True):
        w = window(lo, hi)
        if w is None:
            continue
        g = [axes[k][w[k]] for k in range(3)]
        if inflation > 0:
            gx, gy, gz = (np.maximum(np.maximum(lo[k] - g[k], g[k] - hi[k]), 0.0) for k in range(3))
            d2 = gx[:, None, None] ** 2 + gy[None, :, None] ** 2 + gz[None, None, :] ** 2
            blocked[w] |= d2 < inflation**2
        else:  # strictly inside (signed distance < 0), as for the spheres and the walls
            ix, iy, iz = ((lo[k] < g[k]) & (g[k] < hi[k]) for k in range(3))
            blocked[w] |= ix[:, None, None] & iy[None, :, None] & iz[None, None, :]
    return OccupancyGrid(blocked, float(resolution), float(inflation))
