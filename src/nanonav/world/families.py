"""Scene families beyond the paper's (registered on import of :mod:`nanonav.world`).

The paper's scenes (``rect``/``sphere``/``mixed``) fill 2-3% of the workspace and leave the
straight line free in most scenes, so a greedy policy solves nearly all of them. These families
are built so that local decisions fail in known ways:

- ``porous``: a porous material (packed bed, sintered filter, trabecular bone): many small
  spheres at a volume fraction of 5-15%; start and goal on opposite faces.
- ``fibre``: a textile or fibrous scaffold (woven fabric, electrospun mesh, collagen network):
  a lattice of long thin fibres along all three axes with some fibres missing.
- ``maze``: a layered medium (stacked membranes, tissue layers): walls across the workspace,
  each with one small opening, consecutive openings far apart, so the shortest path is at
  least twice the straight line.
- ``trap``: concave pockets (crypts, blind pores): box cups in front of the goal that open away
  from it, so a robot that heads straight for the goal flies into a dead end.

Each family is a function ``(spec, rng) -> Scene | None`` for
:func:`nanonav.world.generators.generate`, which keeps the first candidate that passes the
``d_safe`` feasibility check; the families are designed so that rejection is rare. Lengths in
mm. Absolute feature sizes (radii, fibre widths, openings, cups) are robot-scale and do not
grow with the workspace side L; counts scale with L where the family says so.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np

from nanonav.world.conditions.limits import Limits
from nanonav.world.generators import ScenarioSpec, clear_of, make_scene, register_family
from nanonav.world.geometry import Obstacles, path_length, segment_hits
from nanonav.world.scenes import Scene

Vec = np.ndarray
BoxList = list[tuple[Vec, Vec]]

# ----------------------------------------------------------------------------- porous

#: Target solid volume fraction by difficulty (the range each scene draws from).
POROUS_FRACTION: dict[str, tuple[float, float]] = {
    "simple": (0.05, 0.08),
    "medium": (0.08, 0.11),
    "difficult": (0.11, 0.14),
}
#: Sphere count range at L = 100 mm (scaled with (L/100)^3 for other sizes).
POROUS_COUNT = (150, 250)
#: Sphere radius range, mm.
POROUS_RADIUS = (2.0, 6.0)

# ------------------------------------------------------------------------------ fibre

#: Lattice spacing range per axis before jitter, mm; with the jitter the centre distance of
#: neighbouring parallel fibres stays within 10-16 mm.
FIBRE_SPACING = (11.0, 15.0)
#: Per-fibre position jitter (each transverse axis), mm.
FIBRE_JITTER = 0.5
#: Fibre cross-section side range, mm (each fibre a square rod).
FIBRE_WIDTH = (1.6, 2.4)
#: Probability that a fibre is missing, by difficulty.
FIBRE_MISSING: dict[str, float] = {"simple": 0.4, "medium": 0.25, "difficult": 0.1}

# ------------------------------------------------------------------------------- maze

#: Number of walls by difficulty (fewer when L is small: walls stay >= MAZE_MIN_GAP apart).
MAZE_WALLS: dict[str, int] = {"simple": 2, "medium": 3, "difficult": 4}
MAZE_MIN_GAP = 12.0  # mm between wall centres
MAZE_THICKNESS = (2.5, 3.5)  # wall thickness, mm
MAZE_OPENING = (7.0, 9.0)  # side of each square opening, mm
MAZE_BORDER = 3.0  # wall material kept between an opening and the side walls, mm
#: Target length of the polyline start -> opening centres -> goal, in straight-line lengths.
#: Capped so the best path stays flyable: the default energy budget drives about 3 L.
MAZE_DETOUR = (2.4, 2.7)
#: A candidate is redrawn unless every path with clearance d_safe is provably at least this
#: many times the straight start-goal distance (see :func:`maze_lower_bound`).
MAZE_MIN_DETOUR = 2.0
#: Smallest workspace side (mm) that holds a maze with a 2x detour.
MAZE_MIN_SIZE = 40.0
#: Every maze scene carries this budget (steps and energy, in workspace lengths): its paths
#: are long by design (2.4-2.7 straight lengths through the openings, more when flown).
MAZE_LIMITS = Limits(step_lengths=10.0, energy_lengths=10.0)
#: Trap scenes carry the same: a navigator that heads into a cup must back out of it, so its
#: path is long by design (the family exists to measure that escape, not the budget).
TRAP_LIMITS = MAZE_LIMITS

# ------------------------------------------------------------------------------- trap

#: Number of cups by difficulty; the first always sits on the straight start-goal line.
TRAP_CUPS: dict[str, int] = {"simple": 1, "medium": 2, "difficult": 3}
TRAP_WIDTH = (18.0, 28.0)  # inner side of a cup's mouth, mm (capped at 0.4 L)
TRAP_DEPTH = (12.0, 20.0)  # inner depth, mm (capped at 0.3 L)
TRAP_WALL = 2.0  # cup wall thickness, mm
TRAP_GAP = 6.0  # minimum free gap between two cups, mm
#: Smallest workspace side (mm) with room to fly round a cup.
TRAP_MIN_SIZE = 40.0


# ----------------------------------------------------------------------------- helpers


def _face_endpoints(
    spec: ScenarioSpec, rng: np.random.Generator, lateral: tuple[float, float], depth: float = 2.0
) -> tuple[Vec, Vec]:
    """Start near the x = 0 face and goal near the x = L face (canonical frame), each
    ``endpoint_margin`` plus up to ``depth`` mm from its face, lateral coordinates drawn in
    ``lateral`` (fractions of L)."""
    m, size = spec.endpoint_margin, spec.size
    start = np.empty(3)
    goal = np.empty(3)
    start[0] = m + rng.uniform(0.0, depth)
    goal[0] = size - m - rng.uniform(0.0, depth)
    start[1:] = rng.uniform(lateral[0] * size, lateral[1] * size, size=2)
    goal[1:] = rng.uniform(lateral[0] * size, lateral[1] * size, size=2)
    return start, goal


class _Frame:
    """Maps the canonical frame (progress along x) to the world: an axis permutation and an
    optional mirror of the progress axis, both drawn per scene so no family prefers an axis."""

    def __init__(self, size: float, rng: np.random.Generator):
        self.size = size
        self.perm = rng.permutation(3)  # world axis of each canonical axis
        self.flip = bool(rng.random() < 0.5)

    def point(self, p: Vec) -> Vec:
        q = np.array(p, dtype=np.float64)
        if self.flip:
            q[0] = self.size - q[0]
        out = np.empty(3)
        out[self.perm] = q
        return out

    def box(self, lo: Vec, hi: Vec) -> tuple[Vec, Vec]:
        a, b = np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)
        if self.flip:
            a[0], b[0] = self.size - b[0], self.size - a[0]
        wa, wb = np.empty(3), np.empty(3)
        wa[self.perm], wb[self.perm] = a, b
        return wa, wb


def _with_meta(scene: Scene, **meta: object) -> Scene:
    """The scene with family-specific metadata (merged into ``meta`` by ``generate``)."""
    return Scene(scene.size, scene.spheres, scene.boxes, scene.start, scene.goal, dict(meta))


def _require_size(spec: ScenarioSpec, minimum: float) -> None:
    """Fail fast, naming the field, where a family's robot-scale features cannot fit."""
    if spec.size < minimum:
        raise ValueError(
            f"size: kind {spec.kind!r} needs a workspace of at least {minimum:g} mm, "
            f"got {spec.size:g} (use a larger size or another kind)"
        )


def _point_box_distance(p: Vec, lo: Vec, hi: Vec) -> float:
    return float(np.linalg.norm(np.maximum(np.maximum(lo - p, p - hi), 0.0)))


def _box_box_distance(lo1: Vec, hi1: Vec, lo2: Vec, hi2: Vec) -> float:
    return float(np.linalg.norm(np.maximum(np.maximum(lo2 - hi1, lo1 - hi2), 0.0)))


# ----------------------------------------------------------------------------- porous


def _radii_for_volume(u: Vec, volume: float, r_lo: float, r_hi: float) -> Vec:
    """Radii ``r_lo + (r_hi - r_lo) u^s`` whose spheres hold ``volume`` mm^3 in total.

    The exponent s is found by bisection (the total volume falls as s grows), so the count
    and the volume fraction are both met while every radius stays in [r_lo, r_hi].
    """

    def total(s: float) -> float:
        r = r_lo + (r_hi - r_lo) * u**s
        return float(np.sum(4.0 / 3.0 * math.pi * r**3))

    lo, hi = -6.0, 6.0  # log2 of s
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if total(2.0**mid) > volume:
            lo = mid
        else:
            hi = mid
    return r_lo + (r_hi - r_lo) * u ** (2.0 ** (0.5 * (lo + hi)))


@register_family("porous")
def porous_family(spec: ScenarioSpec, rng: np.random.Generator) -> Scene | None:
    """A porous material: 150-250 spheres (at L = 100 mm; the count scales with L^3) of radius
    2-6 mm at a solid volume fraction set by difficulty (5-8%, 8-11%, 11-14%), start and goal
    near opposite faces.

    Spheres may overlap (sintered grains); the summed sphere volume is set to
    ``-ln(1 - phi) L^3``, which for uniformly placed spheres leaves a union volume close to
    ``phi L^3``. Sphere centres keep each sphere inside the workspace.
    """
    size = spec.size
    phi = rng.uniform(*POROUS_FRACTION[spec.difficulty])
    volume = -math.log1p(-phi) * size**3
    scale = (size / 100.0) ** 3
    r_lo, r_hi = POROUS_RADIUS
    # Enough spheres that the mean sphere stays below 0.72 of the largest (keeps radii spread).
    n_needed = volume / (0.72 * 4.0 / 3.0 * math.pi * r_hi**3)
    n_lo = max(math.ceil(POROUS_COUNT[0] * scale), math.ceil(n_needed), 1)
    n_hi = max(math.floor(POROUS_COUNT[1] * scale), n_lo)
    n = int(rng.integers(n_lo, n_hi + 1))
    radii = _radii_for_volume(rng.random(n), volume, r_lo, r_hi)

    frame = _Frame(size, rng)
    start, goal = (frame.point(p) for p in _face_endpoints(spec, rng, (0.15, 0.85)))
    ends = np.stack([start, goal])
    margin = spec.endpoint_margin
    centres = rng.uniform(radii[:, None], size - radii[:, None], size=(n, 3))
    for _ in range(100):  # redraw the spheres that crowd the start or the goal
        gap = np.linalg.norm(centres[:, None, :] - ends[None], axis=-1).min(axis=1) - radii
        bad = gap < margin
        if not bad.any():
            break
        r_bad = radii[bad, None]
        centres[bad] = rng.uniform(r_bad, size - r_bad, size=(int(bad.sum()), 3))
    else:
        return None
    scene = make_scene(spec, start, goal, list(zip(centres, radii, strict=True)), [])
    return _with_meta(scene, target_volume_fraction=round(float(phi), 6))


# ------------------------------------------------------------------------------ fibre


def _fibre_lattice(spec: ScenarioSpec, rng: np.random.Generator) -> tuple[BoxList, Vec]:
    """The rods of a cubic fibre lattice: for each axis, rods along it at every node of the
    lattice's grid in the other two axes, each rod jittered, ~2 mm thick, possibly missing."""
    size = spec.size
    spacing = rng.uniform(*FIBRE_SPACING, size=3)
    grids = []
    for k in range(3):
        first = rng.uniform(0.0, spacing[k])
        grids.append(np.arange(first, size, spacing[k]))
    p_missing = FIBRE_MISSING[spec.difficulty]
    boxes: BoxList = []
    for axis in range(3):
        a, b = (k for k in range(3) if k != axis)
        ua, ub = np.meshgrid(grids[a], grids[b], indexing="ij")
        ua, ub = ua.ravel(), ub.ravel()
        keep = rng.random(len(ua)) >= p_missing
        jitter = rng.uniform(-FIBRE_JITTER, FIBRE_JITTER, size=(len(ua), 2))
        half = 0.5 * rng.uniform(*FIBRE_WIDTH, size=len(ua))
        for i in np.flatnonzero(keep):
            lo, hi = np.zeros(3), np.full(3, size)
            for k, centre in ((a, ua[i] + jitter[i, 0]), (b, ub[i] + jitter[i, 1])):
                lo[k], hi[k] = centre - half[i], centre + half[i]
            boxes.append((lo, hi))
    return boxes, spacing


@register_family("fibre")
def fibre_family(spec: ScenarioSpec, rng: np.random.Generator) -> Scene | None:
    """A textile-like fibre lattice: long square rods (1.6-2.4 mm across) along all three axes,
    through every node of a cubic grid with 11-15 mm spacing per axis (each rod jittered by up
    to 0.5 mm, so neighbours are 10-16 mm apart); a share of the rods is missing (simple 40%,
    medium 25%, difficult 10%). Start and goal sit in lattice cells near opposite faces.
    """
    boxes, spacing = _fibre_lattice(spec, rng)
    obstacles = Obstacles.build(
        box_min=[lo for lo, _ in boxes] or np.zeros((0, 3)),
        box_max=[hi for _, hi in boxes] or np.zeros((0, 3)),
    )
    frame = _Frame(spec.size, rng)
    margin = spec.endpoint_margin
    ends = []
    for which in (0, 1):
        for _ in range(64):  # a point near the face that lies in a cell, clear of every rod
            s, g = _face_endpoints(spec, rng, (0.15, 0.85), depth=float(spacing.max()))
            p = frame.point(s if which == 0 else g)
            if clear_of(p, obstacles, margin):
                ends.append(p)
                break
        else:
            return None
    scene = make_scene(spec, ends[0], ends[1], [], boxes)
    return _with_meta(scene, fibre_spacing_mm=[round(float(s), 6) for s in spacing])


# ------------------------------------------------------------------------------- maze


def maze_lower_bound(start: Vec, goal: Vec, openings: BoxList, clearance: float = 0.0) -> float:
    """A lower bound (mm) on the length of every path through the maze that keeps
    ``clearance`` from the walls.

    Every wall spans the whole cross-section, so a path must pass the openings in order, and
    inside a wall's slab it stays ``clearance`` inside the opening's edges; its length is at
    least the sum of the gaps between consecutive pieces (start, the openings shrunk laterally
    by ``clearance``, goal). The openings are boxes whose first axis crosses the wall.
    """
    shrink = np.array([0.0, clearance, clearance])
    boxes = [(lo + shrink, np.maximum(hi - shrink, lo + shrink)) for lo, hi in openings]
    total = _point_box_distance(start, *boxes[0]) + _point_box_distance(goal, *boxes[-1])
    for (lo1, hi1), (lo2, hi2) in itertools.pairwise(boxes):
        total += _box_box_distance(lo1, hi1, lo2, hi2)
    return total


def _wall_with_opening(x0: float, x1: float, lo: Vec, hi: Vec, size: float) -> BoxList:
    """Four boxes filling the slab x0 <= x <= x1 except the opening [lo, hi] in (y, z)."""
    parts = [
        ((x0, 0.0, 0.0), (x1, lo[0], size)),
        ((x0, hi[0], 0.0), (x1, size, size)),
        ((x0, lo[0], 0.0), (x1, hi[0], lo[1])),
        ((x0, lo[0], hi[1]), (x1, hi[0], size)),
    ]
    return [(np.array(a), np.array(b)) for a, b in parts]


def _polygon_radius(
    xs: Vec, start: Vec, goal: Vec, angles: Vec, target: float, r_max: float
) -> float:
    """Radius of the lateral polygon whose polyline start -> openings -> goal is ``target``
    straight lengths long (bisection: the length grows with the radius), at most ``r_max``."""
    straight = float(np.linalg.norm(goal - start))
    x = np.concatenate([[start[0]], xs, [goal[0]]])
    unit = np.stack([np.cos(angles), np.sin(angles)], axis=-1)

    def ratio(r: float) -> float:
        pts = np.column_stack([x, r * unit])
        return path_length(pts) / straight

    if ratio(r_max) <= target:
        return r_max
    lo, hi = 0.0, r_max
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ratio(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


@register_family("maze")
def maze_family(spec: ScenarioSpec, rng: np.random.Generator) -> Scene | None:
    """A layered maze: 2/3/4 walls (simple/medium/difficult; fewer if L < 12 mm per wall)
    across the workspace, perpendicular to one axis, each 2.5-3.5 mm thick with one square
    opening of 7-9 mm.

    Seen along the axis, start and goal share one vertex of a regular polygon and the openings
    take the others in turn, so consecutive openings are far apart and the path winds round
    the polygon; its radius is set so that the polyline through the opening centres is
    2.4-2.7 straight lengths (short enough to fly on the default energy budget). A candidate
    whose lower bound for paths with clearance ``d_safe`` (:func:`maze_lower_bound`) is below
    twice the straight line is redrawn, so the straight line is always blocked and every
    path is at least 2x as long. Maze scenes carry ``limits`` of 10 and 10 workspace lengths
    (:data:`MAZE_LIMITS`), so any navigator gets the budget a maze needs without a suite.
    """
    size = spec.size
    _require_size(spec, MAZE_MIN_SIZE)
    n = max(1, min(MAZE_WALLS[spec.difficulty], math.floor(size / MAZE_MIN_GAP) - 1))
    h = rng.uniform(*MAZE_OPENING)
    half_span = 0.5 * size - (0.5 * h + MAZE_BORDER)  # opening centres stay this near the middle
    pitch = size / (n + 1)
    xs = pitch * np.arange(1, n + 1) + rng.uniform(-0.1, 0.1, size=n) * pitch
    thick = rng.uniform(*MAZE_THICKNESS, size=n)
    start, goal = _face_endpoints(spec, rng, (0.0, 0.0))
    # Polygon vertex angles: the start's, then one per opening (slightly irregular), then the
    # start's again for the goal.
    step = (1.0 if rng.random() < 0.5 else -1.0) * 2.0 * math.pi / (n + 1)
    turns = np.arange(n + 2) * step
    turns[1:-1] += rng.uniform(-0.1, 0.1, size=n) * step
    angles = rng.uniform(0.0, 2.0 * math.pi) + turns
    target = rng.uniform(*MAZE_DETOUR)
    radius = _polygon_radius(xs, start, goal, angles, target, half_span)
    centre = 0.5 * size + rng.uniform(-1.0, 1.0, size=2) * (half_span - radius)
    lateral = centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    start[1:], goal[1:] = lateral[0], lateral[-1]
    openings: BoxList = []
    boxes: BoxList = []
    for x, t, c in zip(xs, thick, lateral[1:-1], strict=True):
        lo, hi = c - 0.5 * h, c + 0.5 * h
        openings.append((np.array([x - 0.5 * t, *lo]), np.array([x + 0.5 * t, *hi])))
        boxes += _wall_with_opening(x - 0.5 * t, x + 0.5 * t, lo, hi, size)
    bound = maze_lower_bound(start, goal, openings, spec.d_safe)
    straight = float(np.linalg.norm(goal - start))
    if bound < MAZE_MIN_DETOUR * straight:
        return None
    frame = _Frame(size, rng)
    world_boxes = [frame.box(lo, hi) for lo, hi in boxes]
    scene = make_scene(spec, frame.point(start), frame.point(goal), [], world_boxes)
    scene = _with_meta(scene, walls=n, detour_lower_bound=round(bound / straight, 6))
    return replace(scene, limits=MAZE_LIMITS)


# ------------------------------------------------------------------------------- trap


def cup_boxes(
    axis: int, sign: int, bottom: float, centre: Vec, width: float, depth: float, wall: float
) -> BoxList:
    """Five boxes forming a square cup (a bottom plate and four side walls) open on one side.

    The cup's axis is ``axis``; its bottom plate's inner face is at coordinate ``bottom`` on
    that axis, the plate lies on the ``sign`` side of it (+1: towards larger coordinates) and
    the mouth, ``depth`` away, opens towards ``-sign``. ``centre`` gives the two other
    coordinates (in increasing axis order); ``width`` is the inner side of the mouth.
    """
    lat = [k for k in range(3) if k != axis]
    w2, out = 0.5 * width, 0.5 * width + wall
    a0, a1 = sorted((bottom, bottom - sign * depth))
    p0, p1 = sorted((bottom, bottom + sign * wall))
    spans = [
        ((p0, p1), (-out, out), (-out, out)),  # bottom plate
        ((a0, a1), (-out, -w2), (-out, out)),  # side walls across the first lateral axis
        ((a0, a1), (w2, out), (-out, out)),
        ((a0, a1), (-w2, w2), (-out, -w2)),  # side walls across the second lateral axis
        ((a0, a1), (-w2, w2), (w2, out)),
    ]
    boxes: BoxList = []
    for along, first, second in spans:
        lo, hi = np.empty(3), np.empty(3)
        lo[axis], hi[axis] = along
        lo[lat[0]], hi[lat[0]] = centre[0] + first[0], centre[0] + first[1]
        lo[lat[1]], hi[lat[1]] = centre[1] + second[0], centre[1] + second[1]
        boxes.append((lo, hi))
    return boxes


def _bounds(boxes: BoxList) -> tuple[Vec, Vec]:
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


def _extra_cup(
    spec: ScenarioSpec,
    rng: np.random.Generator,
    start: Vec,
    goal: Vec,
    taken: list[tuple[Vec, Vec]],
    approach: tuple[Vec, Vec],
) -> BoxList | None:
    """A cup somewhere between start and goal whose bottom faces the goal (its axis is the
    dominant axis of goal - centre), clear of the other cups, of both endpoints and of the
    ``approach`` segment (the straight line up to the first cup's mouth, kept free so that the
    first cup is what a robot heading for the goal meets first)."""
    size = spec.size
    width_cap, depth_cap = 0.4 * size, 0.3 * size
    ends = np.stack([start, goal])
    for _ in range(100):
        w = rng.uniform(TRAP_WIDTH[0], max(TRAP_WIDTH[0], min(TRAP_WIDTH[1], width_cap)))
        d = rng.uniform(TRAP_DEPTH[0], max(TRAP_DEPTH[0], min(TRAP_DEPTH[1], depth_cap)))
        c = rng.uniform(0.0, size, size=3)
        c[0] = start[0] + rng.uniform(0.25, 0.85) * (goal[0] - start[0])
        to_goal = goal - c
        axis = int(np.argmax(np.abs(to_goal)))
        sign = 1 if to_goal[axis] > 0 else -1
        cup = cup_boxes(axis, sign, c[axis], np.delete(c, axis), w, d, TRAP_WALL)
        lo, hi = _bounds(cup)
        if np.any(lo < TRAP_WALL) or np.any(hi > size - TRAP_WALL):
            continue
        if any(np.all(lo - TRAP_GAP < t_hi) & np.all(t_lo < hi + TRAP_GAP) for t_lo, t_hi in taken):
            continue  # overlaps (or crowds) another cup
        obs = Obstacles.build(box_min=[b[0] for b in cup], box_max=[b[1] for b in cup])
        a, b = approach
        if clear_of(ends, obs, spec.endpoint_margin) and not segment_hits(
            a[None], b[None], obs, margin=spec.endpoint_margin
        ):
            return cup
    return None


@register_family("trap")
def trap_family(spec: ScenarioSpec, rng: np.random.Generator) -> Scene | None:
    """Concave pockets: square box cups (5 boxes each: inner mouth 18-28 mm, depth 12-20 mm,
    2 mm walls) whose bottoms face the goal and whose mouths open away from it; 1/2/3 cups
    (simple/medium/difficult) at L >= 100 mm, fewer below (the count scales with L^2).

    Start and goal are near opposite faces. The first cup sits on the straight start-goal line
    with the line entering its mouth, so a policy that heads for the goal flies into it and
    must back out; the others sit between start and goal.
    """
    size = spec.size
    _require_size(spec, TRAP_MIN_SIZE)
    start, goal = _face_endpoints(spec, rng, (0.35, 0.65))
    goal[1:] = np.clip(start[1:] + rng.uniform(-0.1, 0.1, size=2) * size, 0.3 * size, 0.7 * size)
    w = rng.uniform(TRAP_WIDTH[0], max(TRAP_WIDTH[0], min(TRAP_WIDTH[1], 0.4 * size)))
    d = rng.uniform(TRAP_DEPTH[0], max(TRAP_DEPTH[0], min(TRAP_DEPTH[1], 0.3 * size)))
    bottom = start[0] + rng.uniform(0.5, 0.7) * (goal[0] - start[0])

    def line_at(x: float) -> Vec:
        return start[1:] + (x - start[0]) / (goal[0] - start[0]) * (goal[1:] - start[1:])

    # Centre the mouth on the line; shift it only as far as keeps the line >= 4 mm inside.
    drift = np.abs(line_at(bottom) - line_at(bottom - d))
    slack = np.maximum(0.5 * w - 4.0 - 0.5 * drift, 0.0)
    centre = line_at(bottom - 0.5 * d) + rng.uniform(-1.0, 1.0, size=2) * slack
    cups = [cup_boxes(0, 1, bottom, centre, w, d, TRAP_WALL)]
    mouth = bottom - d
    approach = (start, np.array([mouth, *line_at(mouth)]))
    # Cups are robot-scale, so a small workspace holds fewer: scale the count with the area.
    base = TRAP_CUPS[spec.difficulty]
    n_cups = max(1, min(base, int(base * (size / 100.0) ** 2)))
    for _ in range(n_cups - 1):
        cup = _extra_cup(spec, rng, start, goal, [_bounds(c) for c in cups], approach)
        if cup is None:
            return None
        cups.append(cup)
    frame = _Frame(size, rng)
    boxes = [frame.box(lo, hi) for cup in cups for lo, hi in cup]
    scene = make_scene(spec, frame.point(start), frame.point(goal), [], boxes)
    return replace(_with_meta(scene, cups=len(cups)), limits=TRAP_LIMITS)
