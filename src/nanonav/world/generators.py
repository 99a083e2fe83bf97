"""Seeded scenario generators: ``ScenarioSpec`` -> :class:`Scene`.

Each scene family is one function registered with :func:`register_family`; it draws a candidate
scene from a NumPy generator and :func:`generate` keeps the first candidate that passes the
feasibility check (a path with clearance ``d_safe`` exists). The same spec and seed give the
same scene on every machine (NumPy's PCG64 stream is platform independent).

Built-in families (docs/design.md): ``rect`` (boxes, edges 8-15 mm), ``sphere`` (diameter 8-12 mm)
and ``mixed`` (each obstacle a box or a sphere with probability 1/2). Difficulty sets the
obstacle count: simple 8-11, medium 12-17, difficult 18-24. A share ``corridor_fraction`` of
the obstacles is centred near the straight start-goal segment so that the straight line is
usually blocked; the rest are placed uniformly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from nanonav.world.geometry import Obstacles, obstacle_distance, wall_distance
from nanonav.world.grids import inflated_grid
from nanonav.world.physics import D_SAFE
from nanonav.world.scenes import Box, Scene, Sphere
from nanonav.world.seeds import (
    EVAL_SEED_OFFSET,  # noqa: F401  (re-exported)
    scene_rng,
)
from nanonav.world.validate import check_settings, fraction, nonnegative, one_of, positive, whole

DIFFICULTIES: dict[str, tuple[int, int]] = {
    "simple": (8, 11),
    "medium": (12, 17),
    "difficult": (18, 24),
}
GENERATOR_VERSION = 1


#: Largest side the generator accepts, mm. Its feasibility check is a voxel grid of about
#: (L / min(1, L / 100))^3 cells: its memory and time grow with the cube of the size.
MAX_GENERATE_SIZE_MM = 500.0

@dataclass(frozen=True)
class ScenarioSpec:
    """What scene to make.

    Attributes:
        size: workspace side L, mm (the paper uses 50, 100 and 200).
        kind: scene family name (see :func:`families`).
        difficulty: ``simple``, ``medium`` or ``difficult``.
        seed: any non-negative integer; same spec and seed, same scene.
        corridor_fraction: share of obstacles centred near the start-goal segment.
        d_safe: clearance (mm) the guaranteed path keeps from obstacles and walls.
        max_attempts: candidates drawn before giving up.
    """

    size: float = positive(100.0)
    kind: str = "mixed"
    difficulty: str = one_of("difficult", DIFFICULTIES)
    seed: int = whole(0, low=0)
    corridor_fraction: float = fraction(0.5)
    d_safe: float = nonnegative(D_SAFE)
    max_attempts: int = whole(200, low=1)

    def __post_init__(self) -> None:
        check_settings(self)
        if self.size > MAX_GENERATE_SIZE_MM:
            raise ValueError(f"size: must be <= {MAX_GENERATE_SIZE_MM:g} mm (the feasibility "
                             f"grid grows with the cube of the size), got {self.size:g}")
        if not isinstance(self.kind, str) or self.kind not in _FAMILIES:
            raise ValueError(
                f"kind: unknown scene kind {self.kind!r} (choose from {', '.join(families())})"
            )
        # Start and goal keep endpoint_margin from the walls and lie 0.5 L apart: below
        # 4 margins the free cube is too small to hold such a pair reliably.
        if self.size < 4.0 * self.endpoint_margin:
            raise ValueError(
                f"size: {self.size:g} mm is too small for d_safe {self.d_safe:g} mm "
                f"(need at least {4.0 * self.endpoint_margin:.3g} mm; lower d_safe or grow size)"
            )

    @property
    def check_resolution(self) -> float:
        """Voxel size (mm) of the feasibility check: about 100 voxels per side, at most 1 mm."""
        return min(1.0, self.size / 100.0)

    @property
    def endpoint_margin(self) -> float:
        """Clearance (mm) of start and goal: d_safe plus enough to reach the check's grid."""
        return self.d_safe + 1.5 * self.check_resolution

    def with_seed(self, seed: int) -> ScenarioSpec:
        return replace(self, seed=int(seed))


#: A family draws one candidate scene (or None when placement failed) from the generator.
FamilyFn = Callable[[ScenarioSpec, np.random.Generator], Scene | None]
_FAMILIES: dict[str, FamilyFn] = {}


def register_family(name: str) -> Callable[[FamilyFn], FamilyFn]:
    """Decorator: make a scene family selectable by ``kind=name`` everywhere."""

    def deco(fn: FamilyFn) -> FamilyFn:
        _FAMILIES[name] = fn
        return fn

    return deco


def families() -> list[str]:
    """Names of all registered scene families."""
    return sorted(_FAMILIES)


class GenerationError(ValueError, RuntimeError):
    """No feasible scene was found within ``max_attempts``.

    A ``ValueError`` (the spec asks for something this family cannot make, so the CLI reports
    it as bad input) and, for older callers, a ``RuntimeError``.
    """


def generate(spec: ScenarioSpec) -> Scene:
    """Make the scene for ``spec``: draw candidates until one is feasible."""
    rng = scene_rng(GENERATOR_VERSION, spec.seed)
    for attempt in range(spec.max_attempts):
        scene = _FAMILIES[spec.kind](spec, rng)
        if scene is not None and is_feasible(scene, spec.d_safe, spec.check_resolution):
            meta = {
                "kind": spec.kind,
                "difficulty": spec.difficulty,
                "seed": int(spec.seed),
                "attempt": attempt,
                "generator": GENERATOR_VERSION,
                **scene.meta,
            }
            return replace(scene, meta=meta)
    raise GenerationError(
        f"kind {spec.kind!r}: no feasible scene in {spec.max_attempts} attempts (seed {spec.seed})"
    )


def is_feasible(scene: Scene, d_safe: float, resolution: float) -> bool:
    """Whether a path with clearance ``d_safe`` joins start and goal.

    The scene's inflated grid (:func:`nanonav.world.grids.inflated_grid`) at this check's own
    inflation, its outer layer left as the walls have it: nodes are kept when at least
    ``d_safe + resolution / 2`` from every obstacle and wall, so every 6-connected edge between
    kept nodes keeps ``d_safe``; the start and goal must reach their nearest node the same way.
    Conservative: a feasible verdict is a guarantee, an infeasible one may occasionally reject a
    tight but valid scene.
    """
    obs = scene.obstacles()
    grid = inflated_grid(scene, d_safe, resolution, inflation=d_safe + 0.5 * resolution,
                         closed=False)
    ends = np.stack([scene.start_array, scene.goal_array])
    idx = grid.index(ends)
    nodes = grid.position(idx)
    if np.any(grid.blocked[tuple(idx.T)]):
        return False
    # The hop from each endpoint to its node: every point on it is within |end - node| of the
    # endpoint, so the endpoint's clearance minus the hop bounds its clearance.
    hop = np.linalg.norm(ends - nodes, axis=-1)
    ok = np.minimum(obstacle_distance(ends, obs), wall_distance(ends, scene.size)) - hop
    if np.any(ok < d_safe):
        return False
    labels, _ = ndimage.label(~grid.blocked)  # 6-connectivity by default
    a, b = labels[tuple(idx[0])], labels[tuple(idx[1])]
    return bool(a != 0 and a == b)


# ------------------------------------------------------------------ shared helpers


def sample_endpoints(
    spec: ScenarioSpec, rng: np.random.Generator, min_separation: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Uniform start and goal at least ``endpoint_margin`` from the walls and
    ``min_separation * L`` apart (rejection sampling, a bounded number of tries)."""
    m = spec.endpoint_margin
    lo, hi = m, spec.size - m
    for _ in range(10_000):
        s, g = rng.uniform(lo, hi, size=(2, 3))
        if np.linalg.norm(g - s) >= min_separation * spec.size:
            return s, g
    raise GenerationError(
        f"size: no start/goal pair {min_separation:g} L apart fits {m:.3g} mm from the walls "
        f"of a {spec.size:g} mm cube"
    )


def clear_of(points: np.ndarray, obstacles: Obstacles, margin: float) -> bool:
    """Whether all ``points`` are at least ``margin`` from every obstacle."""
    return bool(np.all(obstacle_distance(np.atleast_2d(points), obstacles) >= margin))


def make_scene(
    spec: ScenarioSpec,
    start: np.ndarray,
    goal: np.ndarray,
    spheres: list[tuple[np.ndarray, float]],
    boxes: list[tuple[np.ndarray, np.ndarray]],
) -> Scene:
    """Assemble a :class:`Scene` from arrays (floats rounded to 1e-6 mm for tidy files)."""

    def t(v: np.ndarray) -> tuple[float, float, float]:
        x, y, z = (round(float(c), 6) for c in v)
        return (x, y, z)

    return Scene(
        size=(float(spec.size),) * 3,
        spheres=tuple(Sphere(t(c), round(float(r), 6)) for c, r in spheres),
        boxes=tuple(Box(t(lo), t(hi)) for lo, hi in boxes),
        start=t(start),
        goal=t(goal),
    )


# ------------------------------------------------------------- paper families


def _classic(spec: ScenarioSpec, rng: np.random.Generator, p_box: float) -> Scene | None:
    """The paper's scenes: counted boxes/spheres, part of them on the start-goal corridor."""
    start, goal = sample_endpoints(spec, rng)
    lo, hi = DIFFICULTIES[spec.difficulty]
    count = int(rng.integers(lo, hi + 1))
    n_corridor = round(spec.corridor_fraction * count)
    ends = np.stack([start, goal])
    margin = spec.endpoint_margin
    spheres: list[tuple[np.ndarray, float]] = []
    boxes: list[tuple[np.ndarray, np.ndarray]] = []
    for i in range(count):
        for _ in range(50):
            is_box = rng.random() < p_box
            half = rng.uniform(4.0, 7.5, size=3) if is_box else np.full(3, rng.uniform(4.0, 6.0))
            if i < n_corridor:
                centre = start + rng.uniform(0.15, 0.85) * (goal - start)
                centre = centre + rng.normal(0.0, half.mean(), size=3)
            else:
                centre = rng.uniform(0.0, spec.size, size=3)
            if is_box:
                cand = Obstacles.build(box_min=[centre - half], box_max=[centre + half])
            else:
                cand = Obstacles.build([centre], [half[0]])
            if clear_of(ends, cand, margin):
                if is_box:
                    boxes.append((centre - half, centre + half))
                else:
                    spheres.append((centre, float(half[0])))
                break
        else:
            return None
    return make_scene(spec, start, goal, spheres, boxes)


@register_family("rect")
def rect_family(spec: ScenarioSpec, rng: np.random.Generator) -> Scene | None:
    """Axis-aligned boxes with independent edges of 8-15 mm."""
    return _classic(spec, rng, p_box=1.0)


@register_family("sphere")
def sphere_family(spec: ScenarioSpec, rng: np.random.Generator) -> Scene | None:
    """Spheres of diameter 8-12 mm."""
    return _classic(spec, rng, p_box=0.0)


@register_family("mixed")
def mixed_family(spec: ScenarioSpec, rng: np.random.Generator) -> Scene | None:
    """Each obstacle a box or a sphere with probability 1/2."""
    return _classic(spec, rng, p_box=0.5)

