"""Geometry kernels against brute-force references on random inputs.

The references are written independently of the kernels: point distances from the clamped
closest point, one obstacle at a time; segment distances by ternary search of the (convex)
unsigned point distance along the segment, checked again by dense sampling; rays by marching.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nanonav.world.geometry import (
    FAR,
    Obstacles,
    box_distance,
    clearance,
    fibonacci_directions,
    obstacle_distance,
    occupancy_grid,
    pack_obstacles,
    path_clearance,
    ray_cast,
    segment_distance,
    segment_hits,
    segment_intersects,
    sphere_distance,
    wall_distance,
)

pytestmark = pytest.mark.filterwarnings("error")  # the env tests run with warnings as errors
SETTINGS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
SIZE = np.array([100.0, 100.0, 100.0])

# ------------------------------------------------------------------ strategies

# Coordinates in mm. Magnitudes below 1e-100 mm read as 0: squaring them underflows, so a
# distance of 1e-210 mm computes as 0 while the exact slab test still says "apart", a
# disagreement of floating point, not of geometry (hypothesis found it).
coord = st.floats(-20.0, 120.0, allow_nan=False, allow_infinity=False).map(
    lambda x: 0.0 if abs(x) < 1e-100 else x)
point = st.tuples(coord, coord, coord)
extent = st.one_of(
    st.floats(1e-6, 1e-2),  # thin plates
    st.floats(0.1, 30.0),
)


@st.composite
def obstacle_sets(draw, max_spheres: int = 4, max_boxes: int = 4) -> Obstacles:
    spheres = draw(
        st.lists(st.tuples(point, st.floats(0.05, 15.0)), min_size=0, max_size=max_spheres)
    )
    boxes = draw(st.lists(st.tuples(point, st.tuples(extent, extent, extent)), max_size=max_boxes))
    return Obstacles.build(
        [c for c, _ in spheres],
        [r for _, r in spheres],
        [lo for lo, _ in boxes],
        [np.add(lo, e) for lo, e in boxes],
    )


def nonempty(obs: Obstacles) -> bool:
    return obs.n_spheres + obs.n_boxes > 0


# ------------------------------------------------------------------ references


def ref_one(points: np.ndarray, obs: Obstacles, j: int) -> np.ndarray:
    """Signed distance of each point to obstacle ``j`` (spheres first, then boxes)."""
    if j < obs.n_spheres:
        return np.sqrt(((points - obs.centers[j]) ** 2).sum(axis=-1)) - obs.radii[j]
    lo, hi = obs.box_min[j - obs.n_spheres], obs.box_max[j - obs.n_spheres]
    closest = np.clip(points, lo, hi)
    outside = np.sqrt(((points - closest) ** 2).sum(axis=-1))
    depth = np.minimum(points - lo, hi - points).min(axis=-1)  # > 0 inside
    inside = np.all((points > lo) & (points < hi), axis=-1)
    return np.where(inside, -depth, outside)


def ref_point_distances(points: np.ndarray, obs: Obstacles) -> np.ndarray:
    """Signed distance of each point to each obstacle, ``(N, S + B)``, one obstacle at a time."""
    k = obs.n_spheres + obs.n_boxes
    if k == 0:
        return np.full((len(points), 0), np.inf)
    return np.stack([ref_one(points, obs, j) for j in range(k)], axis=1)


def ref_nearest(points: np.ndarray, obs: Obstacles) -> np.ndarray:
    d = ref_point_distances(points, obs)
    return d.min(axis=1) if d.shape[1] else np.full(len(points), np.inf)


def ref_segment_distance(p0: np.ndarray, p1: np.ndarray, obs: Obstacles) -> np.ndarray:
    """Ternary search of each obstacle's unsigned distance along each segment.

    The distance to a convex set is convex along a line, so ternary search converges to the
    minimum; 120 rounds shrink [0, 1] below 1e-21.
    """
    n = len(p0)
    k = obs.n_spheres + obs.n_boxes
    if k == 0:
        return np.full(n, np.inf)
    lo = np.zeros((n, k))
    hi = np.ones((n, k))

    def f(t: np.ndarray) -> np.ndarray:
        out = np.empty_like(t)
        for j in range(k):
            pts = p0 + t[:, j, None] * (p1 - p0)
            out[:, j] = np.maximum(ref_one(pts, obs, j), 0.0)
        return out

    for _ in range(120):
        m1 = lo + (hi - lo) / 3.0
        m2 = hi - (hi - lo) / 3.0
        left = f(m1) < f(m2)
        hi = np.where(left, m2, hi)
        lo = np.where(left, lo, m1)
    best = np.minimum(np.minimum(f(lo), f(np.zeros((n, k)))), f(np.ones((n, k))))
    return best.min(axis=1)


def sampled_segment_distance(p0: np.ndarray, p1: np.ndarray, obs: Obstacles, m: int = 2001):
    t = np.linspace(0.0, 1.0, m)
    pts = (p0[:, None, :] + t[None, :, None] * (p1 - p0)[:, None, :]).reshape(-1, 3)
    d = np.maximum(ref_nearest(pts, obs), 0.0).reshape(len(p0), m)
    return d.min(axis=1)


# ------------------------------------------------------------------ point distances


@SETTINGS
@given(obs=obstacle_sets(), pts=st.lists(point, min_size=1, max_size=30))
def test_point_distances_match_the_analytic_reference(obs: Obstacles, pts: list) -> None:
    p = np.array(pts)
    np.testing.assert_allclose(obstacle_distance(p, obs), ref_nearest(p, obs), atol=1e-9)
    ref = ref_point_distances(p, obs)
    if obs.n_spheres:
        np.testing.assert_allclose(sphere_distance(p, obs), ref[:, : obs.n_spheres], atol=1e-9)
    if obs.n_boxes:
        np.testing.assert_allclose(box_distance(p, obs), ref[:, obs.n_spheres :], atol=1e-9)


@SETTINGS
@given(obs=obstacle_sets(max_spheres=0, max_boxes=1).filter(nonempty), seed=st.integers(0, 2**32))
def test_box_distance_is_a_lower_bound_attained_on_the_surface(obs: Obstacles, seed: int) -> None:
    rng = np.random.default_rng(seed)
    lo, hi = obs.box_min[0], obs.box_max[0]
    p = rng.uniform(lo - 10.0, hi + 10.0, size=(50, 3))
    d = box_distance(p, obs)[:, 0]
    # Dense samples of the solid box are never nearer than an outside point's distance ...
    inner = rng.uniform(lo, hi, size=(4000, 3))
    nearest_sample = np.sqrt(((p[:, None, :] - inner[None]) ** 2).sum(-1)).min(axis=1)
    out = d > 0
    assert np.all(nearest_sample[out] >= d[out] - 1e-9)
    # ... and the clamped point, which lies in the box, is exactly that far.
    closest = np.clip(p, lo, hi)
    np.testing.assert_allclose(np.linalg.norm(p - closest, axis=1)[out], d[out], atol=1e-9)
    assert np.all(d[~out] <= 0)


def test_walls_and_clearance() -> None:
    p = np.array([[1.0, 50.0, 50.0], [50.0, 50.0, 99.5], [-1.0, 5.0, 5.0], [50.0, 50.0, 50.0]])
    np.testing.assert_allclose(wall_distance(p, SIZE), [1.0, 0.5, -1.0, 50.0])
    obs = Obstacles.build([[50.0, 50.0, 60.0]], [5.0])
    np.testing.assert_allclose(clearance(p, obs, SIZE)[3], 5.0)
    np.testing.assert_allclose(wall_distance(p, [100.0, 100.0, 60.0])[3], 10.0)  # non-cubic


def test_empty_obstacle_sets() -> None:
    empty = Obstacles.build()
    p = np.array([[10.0, 20.0, 30.0], [50.0, 50.0, 50.0]])
    assert np.all(np.isinf(obstacle_distance(p, empty)))
    assert np.all(np.isinf(segment_distance(p, p[::-1], empty)))
    assert not segment_intersects(p, p[::-1], empty).any()
    np.testing.assert_allclose(clearance(p, empty, SIZE), wall_distance(p, SIZE))
    rays = ray_cast(p, np.eye(3), empty, SIZE, 1000.0)
    np.testing.assert_allclose(rays, [[90.0, 80.0, 70.0], [50.0, 50.0, 50.0]])
    assert ray_cast(p, np.eye(3), empty, SIZE, 5.0).max() == 5.0
    grid = occupancy_grid(empty, 10.0, 1.0, inflation=1.5)
    walls = clearance(grid.position(np.argwhere(np.ones(grid.blocked.shape))), empty, 10.0) < 1.5
    assert np.array_equal(grid.blocked.reshape(-1), walls)


# ------------------------------------------------------------------ segments


@SETTINGS
@given(
    obs=obstacle_sets().filter(nonempty),
    segs=st.lists(st.tuples(point, point), min_size=1, max_size=8),
)
def test_segment_distance_matches_ternary_search_and_sampling(obs: Obstacles, segs: list) -> None:
    p0 = np.array([a for a, _ in segs])
    p1 = np.array([b for _, b in segs])
    exact = segment_distance(p0, p1, obs)
    np.testing.assert_allclose(exact, ref_segment_distance(p0, p1, obs), atol=1e-7)
    # Sampling can only overestimate, by at most half a sample spacing (1-Lipschitz).
    sampled = sampled_segment_distance(p0, p1, obs)
    spacing = np.linalg.norm(p1 - p0, axis=1) / 2000
    assert np.all(sampled >= exact - 1e-9)
    assert np.all(sampled <= exact + 0.5 * spacing + 1e-9)
    # Zero distance and the contact test agree (away from the rounding edge).
    hits = segment_intersects(p0, p1, obs)
    assert np.all(hits[exact > 1e-9] == False)  # noqa: E712
    assert np.all(hits[exact == 0.0])


@SETTINGS
@given(
    obs=obstacle_sets().filter(nonempty),
    segs=st.lists(st.tuples(point, point), min_size=1, max_size=8),
    margin=st.one_of(st.just(0.0), st.floats(1e-3, 20.0)),
)
def test_segment_hits_with_margin(obs: Obstacles, segs: list, margin: float) -> None:
    p0 = np.array([a for a, _ in segs])
    p1 = np.array([b for _, b in segs])
    ref = ref_segment_distance(p0, p1, obs)
    t = np.linspace(0.0, 1.0, 101)
    samples = p0[:, None, :] + t[None, :, None] * (p1 - p0)[:, None, :]
    # The wall distance is concave along a segment, so its samples' minimum is at an end.
    wall_ref = wall_distance(samples.reshape(-1, 3), SIZE).reshape(len(p0), -1).min(axis=1)
    clear = (np.abs(ref - margin) > 1e-7) & (np.abs(wall_ref - margin) > 1e-7)
    got = segment_hits(p0, p1, obs, margin=margin)
    assert np.array_equal(got[clear], (ref <= margin)[clear])
    got = segment_hits(p0, p1, obs, SIZE, margin=margin)
    assert np.array_equal(got[clear], ((ref <= margin) | (wall_ref < margin))[clear])


def test_segment_hits_rejects_a_negative_margin() -> None:
    with pytest.raises(ValueError, match="margin"):
        segment_hits(np.zeros((1, 3)), np.ones((1, 3)), Obstacles.build(), margin=-1.0)


def _graze(corner_sign: np.ndarray, normal: np.ndarray, delta: float, rng) -> tuple:
    """A box and a segment whose nearest approach is ``delta`` from a corner, edge or face.

    ``normal`` (non-negative, unit) points out of the box's region nearest the feature:
    three positive components for a corner, two for an edge, one for a face. The segment
    lies in the plane ``(x - c) . n = delta``, which separates it from the box.
    """
    lo = rng.uniform(10.0, 40.0, 3)
    hi = lo + rng.uniform(1.0, 20.0, 3)
    n = normal * corner_sign
    feature = np.where(corner_sign > 0, hi, lo)
    # On a face or edge, move along the free axes to a random point of the feature.
    free = normal == 0
    feature = np.where(free, rng.uniform(lo, hi), feature)
    q = feature + delta * n
    u = rng.normal(size=3)
    u -= u.dot(n) * n
    u /= np.linalg.norm(u)
    s = rng.uniform(0.5, 50.0, 2)
    return Obstacles.build(box_min=[lo], box_max=[hi]), q - s[0] * u, q + s[1] * u


@SETTINGS
@given(
    seed=st.integers(0, 2**32),
    feature=st.sampled_from(["corner", "edge", "face"]),
    delta=st.one_of(st.just(0.0), st.floats(1e-6, 1e-3), st.floats(1e-3, 5.0)),
)
def test_segments_grazing_corners_edges_and_faces(seed: int, feature: str, delta: float) -> None:
    rng = np.random.default_rng(seed)
    sign = rng.choice([-1.0, 1.0], 3)
    count = {"corner": 3, "edge": 2, "face": 1}[feature]
    normal = np.zeros(3)
    axes = rng.permutation(3)[:count]
    normal[axes] = rng.uniform(0.2, 1.0, count)
    normal /= np.linalg.norm(normal)
    obs, p0, p1 = _graze(sign, normal, delta, rng)
    d = segment_distance(p0[None], p1[None], obs)[0]
    assert d == pytest.approx(delta, abs=1e-9)
    if delta >= 1e-6:
        assert not segment_intersects(p0[None], p1[None], obs)[0]
        assert segment_hits(p0[None], p1[None], obs, margin=delta * 1.001)[0]
        assert not segment_hits(p0[None], p1[None], obs, margin=delta * 0.999)[0]


def test_touching_a_corner_or_lying_on_a_face_counts_as_contact() -> None:
    obs = Obstacles.build(box_min=[[10.0, 10.0, 10.0]], box_max=[[20.0, 20.0, 20.0]])
    corner = np.array([20.0, 20.0, 20.0])
    p0 = np.array([[30.0, 25.0, 40.0], [5.0, 20.0, 15.0], [15.0, 15.0, 20.0]])
    # ends on the corner; runs along the y = 20 face plane; a zero-length segment on a face
    p1 = np.array([corner, [25.0, 20.0, 15.0], [15.0, 15.0, 20.0]])
    assert segment_intersects(p0, p1, obs).all()
    assert np.all(segment_distance(p0, p1, obs) == 0.0)
    assert segment_hits(p0, p1, obs).all()


@SETTINGS
@given(
    seed=st.integers(0, 2**32),
    thickness=st.floats(1e-7, 1e-2),
    reach=st.floats(0.01, 1000.0),
    axis=st.integers(0, 2),
)
def test_thin_boxes_are_never_tunnelled(seed: int, thickness: float, reach: float, axis: int):
    rng = np.random.default_rng(seed)
    lo = rng.uniform(20.0, 60.0, 3)
    hi = lo + rng.uniform(5.0, 20.0, 3)
    hi[axis] = lo[axis] + thickness
    obs = Obstacles.build(box_min=[lo], box_max=[hi])
    inside = rng.uniform(lo, hi)
    inside[axis] = lo[axis] + 0.5 * thickness
    u = rng.normal(size=3)
    u[axis] = np.sign(u[axis] or 1.0) * max(abs(u[axis]), 0.05)
    u /= np.linalg.norm(u)
    p0 = inside - reach * rng.uniform(0.1, 1.0) * u
    p1 = inside + reach * rng.uniform(0.1, 1.0) * u
    assert segment_intersects(p0[None], p1[None], obs)[0]
    assert segment_distance(p0[None], p1[None], obs)[0] == 0.0
    assert segment_hits(p0[None], p1[None], obs)[0]


def test_path_clearance() -> None:
    obs = Obstacles.build([[50.0, 50.0, 50.0]], [10.0])
    path = np.array([[20.0, 35.0, 50.0], [80.0, 35.0, 50.0], [80.0, 80.0, 50.0]])
    assert path_clearance(path, obs, SIZE) == pytest.approx(5.0)
    assert path_clearance(path[:1], obs, SIZE) == pytest.approx(
        min(np.linalg.norm(path[0] - 50.0) - 10.0, 20.0)
    )
    through = np.array([[20.0, 50.0, 50.0], [80.0, 50.0, 50.0]])
    assert path_clearance(through, obs, SIZE) == 0.0
    assert path_clearance([[20.0, 50.0, 50.0], [120.0, 50.0, 50.0]], obs, SIZE) < 0.0
    with pytest.raises(ValueError, match="path"):
        path_clearance(np.zeros((0, 3)), obs, SIZE)


# ------------------------------------------------------------------ batching


@SETTINGS
@given(
    sets=st.lists(obstacle_sets(), min_size=1, max_size=5),
    seed=st.integers(0, 2**32),
    pad=st.integers(0, 3),
)
def test_batched_padded_sets_equal_unbatched_rows(sets: list, seed: int, pad: int) -> None:
    rng = np.random.default_rng(seed)
    n = len(sets)
    batch = pack_obstacles(sets, n_spheres=pad, n_boxes=pad)
    assert batch.batched and batch.n_spheres >= pad and batch.n_boxes >= pad
    p0 = rng.uniform(0.0, 100.0, (n, 3))
    p1 = p0 + rng.normal(0.0, 10.0, (n, 3))
    dirs = fibonacci_directions(8)
    got = {
        "point": obstacle_distance(p0, batch),
        "segment": segment_distance(p0, p1, batch),
        "hit": segment_intersects(p0, p1, batch),
        "ray": ray_cast(p0, dirs, batch, SIZE, 60.0),
    }
    for i, obs in enumerate(sets):
        row = slice(i, i + 1)
        want_point = obstacle_distance(p0[row], obs)[0]
        want_seg = segment_distance(p0[row], p1[row], obs)[0]
        if np.isinf(want_point):  # nothing but padding: "far away", not infinite
            assert got["point"][i] > 0.1 * FAR and got["segment"][i] > 0.1 * FAR
        else:
            assert got["point"][i] == pytest.approx(want_point, abs=1e-12)
            assert got["segment"][i] == pytest.approx(want_seg, abs=1e-12)
        assert got["hit"][i] == segment_intersects(p0[row], p1[row], obs)[0]
        np.testing.assert_allclose(
            got["ray"][i], ray_cast(p0[row], dirs, obs, SIZE, 60.0)[0], atol=1e-12
        )
    sub = batch.select(np.arange(n)[::-1])
    np.testing.assert_allclose(obstacle_distance(p0[::-1], sub), got["point"][::-1])


# ------------------------------------------------------------------ rays

directions = st.one_of(
    st.sampled_from([tuple(v) for v in np.vstack([np.eye(3), -np.eye(3)])]),
    st.tuples(
        st.sampled_from([-1.0, 0.0, 1.0]),
        st.sampled_from([-1.0, 0.0, 1.0]),
        st.floats(-1.0, 1.0),
    ).filter(lambda v: np.linalg.norm(v) > 0.1),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
        lambda v: np.linalg.norm(v) > 0.1
    ),
)


def _march(o: np.ndarray, u: np.ndarray, obs: Obstacles, max_range: float) -> np.ndarray:
    """Sphere tracing of rays ``u`` from ``o``: step by the clearance, which never oversteps
    the first surface. NaN where a grazing ray had not converged."""
    t = np.zeros(len(u))
    done = np.zeros(len(u), dtype=bool)
    for _ in range(3000):
        c = clearance(o + t[:, None] * u, obs, SIZE)
        done |= (c <= 1e-10) | (t >= max_range)
        if done.all():
            break
        t = np.where(done, t, t + c)
    return np.where(done, np.minimum(t, max_range), np.nan)


@SETTINGS
@given(
    obs=obstacle_sets(),
    origin=st.tuples(st.floats(0.0, 100.0), st.floats(0.0, 100.0), st.floats(0.0, 100.0)),
    dirs=st.lists(directions, min_size=1, max_size=6),
    max_range=st.floats(1.0, 200.0),
)
def test_ray_cast_matches_marching(obs: Obstacles, origin, dirs, max_range: float) -> None:
    o = np.array(origin)
    u = np.array(dirs)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    got = ray_cast(o[None], u, obs, SIZE, max_range)[0]
    assert np.all((got >= 0.0) & (got <= max_range))
    c0 = clearance(o[None], obs, SIZE)[0]
    if c0 < 0:  # inside an obstacle
        assert np.all(got == 0.0)
        return
    if c0 < 1e-9:  # on a surface: whether a ray along it "hits" is a convention; see below
        return
    ts = np.linspace(0.0, max_range, 3001)
    for t_hit, dir_ in zip(got, u, strict=True):
        pts = o + ts[:, None] * dir_
        c = clearance(pts, obs, SIZE)
        # Nothing is hit before the reported distance ...
        assert np.all(c[ts < t_hit - 1e-9] > -1e-9)
        if t_hit < max_range:  # ... and the reported point lies on a surface
            assert abs(clearance((o + t_hit * dir_)[None], obs, SIZE)[0]) < 1e-7
    traced = _march(o, u, obs, max_range)
    ok = ~np.isnan(traced)
    np.testing.assert_allclose(traced[ok], got[ok], atol=1e-6)


def test_rays_from_inside_outside_and_along_faces() -> None:
    obs = Obstacles.build([[50.0, 50.0, 50.0]], [5.0], [[10.0, 10.0, 10.0]], [[20.0, 20.0, 20.0]])
    dirs = np.vstack([np.eye(3), -np.eye(3)])
    inside = np.array([[50.0, 50.0, 52.0], [15.0, 15.0, 15.0], [101.0, 50.0, 50.0]])
    assert np.all(ray_cast(inside, dirs, obs, SIZE, 50.0) == 0.0)
    # Axis-parallel rays: along the box's y = 20 face plane (a grazing contact), just off it,
    # and straight at the sphere.
    o = np.array([[5.0, 20.0, 15.0], [5.0, 20.0 + 1e-9, 15.0], [30.0, 50.0, 50.0]])
    got = ray_cast(o, np.array([[1.0, 0.0, 0.0]]), obs, SIZE, 100.0)[:, 0]
    np.testing.assert_allclose(got, [5.0, 95.0, 15.0])
    # A batch of per-origin directions (N, R, 3).
    per = np.stack([np.eye(3), -np.eye(3), np.eye(3)])
    np.testing.assert_allclose(
        ray_cast(o, per, obs, SIZE, 100.0)[2], [15.0, 50.0, 50.0]
    )


def test_a_ray_or_segment_touching_only_an_edge_hits_it() -> None:
    box = Obstacles.build(box_min=[[10.0, 10.0, 10.0]], box_max=[[20.0, 20.0, 20.0]])
    o = np.array([[10.0, 30.0, 15.0]])
    u = np.array([[1.0, -1.0, 0.0]]) / np.sqrt(2.0)  # meets the box only on its x = y = 20 edge
    assert ray_cast(o, u, box, SIZE, 100.0)[0, 0] == pytest.approx(10.0 * np.sqrt(2.0))
    p1 = np.array([[30.0, 10.0, 15.0]])
    assert segment_intersects(o, p1, box)[0]
    assert segment_distance(o, p1, box)[0] == 0.0
    hair = np.array([[0.0, 1e-6, 0.0]])
    shifted = o + hair  # a hair further out: misses
    assert ray_cast(shifted, u, box, SIZE, 100.0)[0, 0] > 30.0
    assert not segment_intersects(shifted, p1 + hair, box)[0]


def test_occupancy_grid_nodes_on_surfaces_are_free_without_inflation() -> None:
    obs = Obstacles.build([[5.0, 5.0, 5.0]], [2.0], [[1.0, 1.0, 1.0]], [[3.0, 3.0, 9.0]])
    blocked = occupancy_grid(obs, 10.0, 1.0).blocked
    assert blocked[2, 2, 2] and blocked[5, 5, 5]  # interior nodes
    assert not blocked[1, 2, 2] and not blocked[3, 3, 3]  # on box faces and corner
    assert not blocked[7, 5, 5] and not blocked[5, 5, 3]  # on the sphere's surface
    assert not blocked[0].any() and not blocked[10].any()  # walls: only with inflation
    grown = occupancy_grid(obs, 10.0, 1.0, inflation=1.0).blocked
    assert grown[0].all() and grown[10].all() and not grown[1, 5, 9]  # 1 mm from the walls
    # On a face: blocked; exactly 1.0 (not closer than the inflation) and 1.41 away: free.
    assert grown[3, 2, 2] and not grown[4, 2, 2] and not grown[4, 4, 2]


def test_fibonacci_directions_are_unit_and_spread() -> None:
    u = fibonacci_directions(64)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0)
    assert np.linalg.norm(u.mean(axis=0)) < 0.05
    cos = u @ u.T - 2 * np.eye(64)
    assert cos.max() < 0.95  # no two directions nearly coincide


# ------------------------------------------------------------------ occupancy grid


@SETTINGS
@given(
    obs=obstacle_sets(),
    size=st.tuples(st.floats(5.0, 40.0), st.floats(5.0, 40.0), st.floats(5.0, 40.0)),
    resolution=st.floats(0.7, 5.0),
    inflation=st.one_of(st.just(0.0), st.floats(0.01, 4.0)),
)
def test_occupancy_grid_matches_clearance_at_nodes(obs, size, resolution, inflation) -> None:
    grid = occupancy_grid(obs, size, resolution, inflation)
    shape = grid.blocked.shape
    assert shape == tuple(int(np.floor(s / resolution + 1e-9)) + 1 for s in size)
    idx = np.argwhere(np.ones(shape, dtype=bool))
    nodes = grid.position(idx)
    c = np.minimum(ref_nearest(nodes, obs), wall_distance(nodes, size))
    want = c < inflation
    clear = np.abs(c - inflation) > 1e-9
    assert np.array_equal(grid.blocked.reshape(-1)[clear], want[clear])
    assert np.array_equal(grid.index(nodes), idx)


def test_occupancy_grid_rejects_bad_arguments() -> None:
    obs = Obstacles.build()
    with pytest.raises(ValueError, match="resolution"):
        occupancy_grid(obs, 10.0, 0.0)
    with pytest.raises(ValueError, match="resolution"):
        occupancy_grid(obs, 10.0, float("nan"))
    with pytest.raises(ValueError, match="inflation"):
        occupancy_grid(obs, 10.0, 1.0, inflation=-1.0)
    with pytest.raises(ValueError, match="obstacles"):
        occupancy_grid(pack_obstacles([obs, obs]), 10.0, 1.0)


def test_ray_and_direction_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="max_range"):
        ray_cast(np.ones((1, 3)), np.eye(3), Obstacles.build(), SIZE, 0.0)
    with pytest.raises(ValueError, match="n: "):
        fibonacci_directions(-1)
    assert fibonacci_directions(0).shape == (0, 3)


def test_points_and_obstacle_pairs_are_checked() -> None:
    with pytest.raises(ValueError, match="points"):
        obstacle_distance(np.zeros(3), Obstacles.build())
    with pytest.raises(ValueError, match="pair up"):
        Obstacles.build([[0.0, 0.0, 0.0]], [])
