"""Scenario generators: ranges, start/goal rules, feasibility, blocking and determinism.

Feasibility is checked independently of :func:`is_feasible`: a breadth-first search on the
inflated grid produces an explicit polyline start -> goal, and the exact segment geometry must
find it at least ``d_safe`` from every obstacle and wall.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from nanonav.world import generators
from nanonav.world.generators import (
    DIFFICULTIES,
    EVAL_SEED_OFFSET,
    GenerationError,
    ScenarioSpec,
    families,
    generate,
    is_feasible,
    make_scene,
    register_family,
    sample_endpoints,
)
from nanonav.world.geometry import (
    obstacle_distance,
    occupancy_grid,
    path_clearance,
    segment_intersects,
    wall_distance,
)
from nanonav.world.scenes import Scene, Sphere

SIZES = (50.0, 100.0, 200.0)
KINDS = ("rect", "sphere", "mixed")
TOL = 1e-5  # generated coordinates are rounded to 1e-6 mm


def bfs_path(free: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
    """Node indices of a shortest 6-connected path through ``free`` voxels, or None."""
    padded = np.pad(free, 1, constant_values=False)  # a blocked rim: no index wraps around
    shape = padded.shape
    flat = padded.ravel()
    strides = np.array([shape[1] * shape[2], shape[2], 1])
    offsets = np.concatenate([strides, -strides])
    s = np.ravel_multi_index(tuple(np.asarray(start) + 1), shape)
    g = np.ravel_multi_index(tuple(np.asarray(goal) + 1), shape)
    if not (flat[s] and flat[g]):
        return None
    parent = np.full(flat.size, -1, dtype=np.int64)
    parent[s] = s
    frontier = np.array([s])
    while frontier.size and parent[g] < 0:
        nb = (frontier[:, None] + offsets[None, :]).ravel()
        par = np.repeat(frontier, len(offsets))
        ok = flat[nb] & (parent[nb] < 0)
        nb, par = nb[ok], par[ok]
        parent[nb] = par  # duplicates: one write wins, and any of them is a valid parent
        frontier = nb[parent[nb] == par]  # one survivor per newly reached node
    if parent[g] < 0:
        return None
    chain = [g]
    while chain[-1] != s:
        chain.append(int(parent[chain[-1]]))
    return np.array(np.unravel_index(np.array(chain[::-1]), shape)).T - 1


def explicit_path(scene: Scene, d_safe: float, resolution: float) -> np.ndarray | None:
    grid = occupancy_grid(scene.obstacles(), scene.size, resolution, d_safe + 0.5 * resolution)
    ends = np.stack([scene.start_array, scene.goal_array])
    idx = grid.index(ends)
    nodes = bfs_path(~grid.blocked, idx[0], idx[1])
    if nodes is None:
        return None
    return np.vstack([scene.start_array, grid.position(nodes), scene.goal_array])


def check_ranges(scene: Scene, spec: ScenarioSpec) -> None:
    lo, hi = DIFFICULTIES[spec.difficulty]
    assert lo <= scene.n_obstacles <= hi
    if spec.kind == "rect":
        assert not scene.spheres
    if spec.kind == "sphere":
        assert not scene.boxes
    for b in scene.boxes:
        edges = np.subtract(b.max, b.min)
        assert np.all((edges >= 8.0 - TOL) & (edges <= 15.0 + TOL)), edges
    for s in scene.spheres:
        assert 8.0 - TOL <= 2 * s.radius <= 12.0 + TOL
    assert scene.size == (spec.size,) * 3
    ends = np.stack([scene.start_array, scene.goal_array])
    assert np.all(obstacle_distance(ends, scene.obstacles()) >= spec.d_safe - TOL)
    assert np.all(wall_distance(ends, scene.size) >= spec.d_safe - TOL)
    assert scene.straight_distance >= 0.5 * spec.size - TOL
    assert scene.meta["kind"] == spec.kind and scene.meta["difficulty"] == spec.difficulty
    assert scene.meta["seed"] == spec.seed
    scene.validate()  # a well-formed scene file


CELLS = list(itertools.product(SIZES, KINDS, DIFFICULTIES))


@pytest.mark.parametrize(("size", "kind", "difficulty"), CELLS)
def test_every_cell_meets_the_design_rules(size: float, kind: str, difficulty: str) -> None:
    seeds = (0, 1) if size < 200 else (2,)
    for seed in seeds:
        spec = ScenarioSpec(size=size, kind=kind, difficulty=difficulty, seed=seed)
        scene = generate(spec)
        check_ranges(scene, spec)
        assert is_feasible(scene, spec.d_safe, spec.check_resolution)
        if size < 200 or (kind, difficulty) == ("mixed", "difficult"):
            # Independent: an explicit path with the promised clearance, by exact geometry.
            path = explicit_path(scene, spec.d_safe, spec.check_resolution)
            assert path is not None
            assert path_clearance(path, scene.obstacles(), scene.size) >= spec.d_safe - 1e-9


@pytest.mark.parametrize("kind", KINDS)
def test_the_straight_line_is_blocked_in_most_scenes(kind: str) -> None:
    blocked = [
        segment_intersects(s.start_array[None], s.goal_array[None], s.obstacles())[0]
        for s in (
            generate(ScenarioSpec(size=100, kind=kind, difficulty="simple", seed=seed))
            for seed in range(50)
        )
    ]
    # Measured 0.92-0.96 over these seeds; with uniform placement alone it is about 0.1.
    assert np.mean(blocked) >= 0.8


def test_corridor_placement_is_what_blocks_the_line() -> None:
    def share(fraction: float) -> float:
        return float(np.mean([
            segment_intersects(s.start_array[None], s.goal_array[None], s.obstacles())[0]
            for s in (
                generate(ScenarioSpec(size=100, difficulty="difficult", seed=seed,
                                      corridor_fraction=fraction))
                for seed in range(30)
            )
        ]))

    assert share(0.0) < 0.5 < 0.8 <= share(0.5)


def test_same_spec_same_scene_and_seeds_differ() -> None:
    spec = ScenarioSpec(size=100, kind="mixed", difficulty="medium", seed=11)
    a = generate(spec).to_json()
    generate(spec.with_seed(12))  # no hidden state carried between calls
    assert generate(spec).to_json() == a
    others = {generate(spec.with_seed(s)).to_json() for s in range(12, 17)}
    assert a not in others and len(others) == 5
    assert generate(ScenarioSpec(size=100, kind="rect", seed=11)).to_json() != a


def test_same_scene_in_a_fresh_process() -> None:
    spec = ScenarioSpec(size=50, kind="sphere", difficulty="difficult", seed=EVAL_SEED_OFFSET + 3)
    code = (
        "from nanonav.world.generators import ScenarioSpec, generate; "
        f"print(generate(ScenarioSpec(size=50, kind='sphere', difficulty='difficult', "
        f"seed={spec.seed})).to_json())"
    )
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True)
    assert json.loads(out.stdout) == json.loads(generate(spec).to_json())


def test_evaluation_seeds_sit_above_training_seeds() -> None:
    assert EVAL_SEED_OFFSET == 10**9
    scene = generate(ScenarioSpec(size=50, seed=EVAL_SEED_OFFSET))
    assert scene.meta["seed"] == EVAL_SEED_OFFSET
    assert generate(ScenarioSpec(size=50, seed=2**63)).meta["seed"] == 2**63


# ------------------------------------------------------------------ bad arguments


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"size": -100.0}, "size"),
        ({"size": 0}, "size"),
        ({"size": math.nan}, "size"),
        ({"size": math.inf}, "size"),
        ({"size": "100"}, "size"),
        ({"size": True}, "size"),
        ({"size": 5.0}, "size"),  # too small for start and goal d_safe from the walls
        ({"kind": "cubes"}, "kind"),
        ({"kind": None}, "kind"),
        ({"difficulty": "hard"}, "difficulty"),
        ({"difficulty": 3}, "difficulty"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"seed": True}, "seed"),
        ({"corridor_fraction": 1.5}, "corridor_fraction"),
        ({"corridor_fraction": math.nan}, "corridor_fraction"),
        ({"d_safe": -1.0}, "d_safe"),
        ({"d_safe": math.inf}, "d_safe"),
        ({"max_attempts": 0}, "max_attempts"),
    ],
)
def test_bad_spec_arguments_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: "):
        ScenarioSpec(**kwargs)


def test_unknown_kind_lists_the_choices() -> None:
    with pytest.raises(ValueError) as info:
        ScenarioSpec(kind="cubes")
    assert all(k in str(info.value) for k in KINDS)


# ------------------------------------------------------------------ the feasibility check


def plate_scene(hole: float | None) -> Scene:
    """A 40 mm cube split at x = 20 by a 2 mm plate, with an optional square hole (side mm)."""
    boxes: list[tuple[np.ndarray, np.ndarray]] = []
    lo, hi = np.array([19.0, -1.0, -1.0]), np.array([21.0, 41.0, 41.0])
    if hole is None:
        boxes.append((lo, hi))
    else:
        a, b = 20.0 - hole / 2, 20.0 + hole / 2
        # Four slabs around the hole at the centre of the plate.
        boxes += [
            (lo, np.array([21.0, a, 41.0])),
            (np.array([19.0, b, -1.0]), hi),
            (np.array([19.0, a, -1.0]), np.array([21.0, b, a])),
            (np.array([19.0, a, b]), np.array([21.0, b, 41.0])),
        ]
    spec = ScenarioSpec(size=40.0)
    return make_scene(spec, np.array([8.0, 20.0, 20.0]), np.array([32.0, 20.0, 20.0]), [], boxes)


def test_is_feasible_sees_walls_and_holes() -> None:
    d_safe, res = 2.0, 0.4
    assert not is_feasible(plate_scene(None), d_safe, res)
    assert explicit_path(plate_scene(None), d_safe, res) is None
    wide = plate_scene(8.0)  # room for d_safe on every side of the path
    assert is_feasible(wide, d_safe, res)
    path = explicit_path(wide, d_safe, res)
    assert path is not None
    assert path_clearance(path, wide.obstacles(), wide.size) >= d_safe
    narrow = plate_scene(3.9)  # a robot fits through, but 1.95 mm from the rim < d_safe
    assert not is_feasible(narrow, d_safe, res)
    assert explicit_path(narrow, d_safe, res) is None
    assert is_feasible(narrow, 1.0, 0.25)


def test_is_feasible_rejects_endpoints_without_clearance() -> None:
    scene = plate_scene(8.0)
    near_wall = Scene(scene.size, (), scene.boxes, (1.0, 20.0, 20.0), scene.goal)
    assert not is_feasible(near_wall, 2.0, 0.4)
    assert is_feasible(near_wall, 0.5, 0.4)


def test_is_feasible_checks_the_hop_from_endpoint_to_grid() -> None:
    """On a coarse grid the start's nearest node can be free while the start itself sits
    closer than d_safe to an obstacle (behind it, seen from the node)."""
    d_safe, res = 2.0, 4.0
    start = np.full(3, 6.1)  # nearest node (8, 8, 8), 3.3 mm away
    centre = start - (1.5 + 1.0) * np.ones(3) / np.sqrt(3)  # r = 1: start 1.5 mm from it
    scene = Scene((40.0,) * 3, (Sphere(tuple(centre), 1.0),), (), tuple(start), (32.0,) * 3)
    grid = occupancy_grid(scene.obstacles(), scene.size, res, d_safe + 0.5 * res)
    assert np.array_equal(grid.index(start[None])[0], [2, 2, 2])
    assert not grid.blocked[2, 2, 2]
    assert obstacle_distance(start[None], scene.obstacles())[0] == pytest.approx(1.5)
    assert not is_feasible(scene, d_safe, res)
    moved = Scene(scene.size, scene.spheres, (), (8.0,) * 3, scene.goal)
    assert is_feasible(moved, d_safe, res)


# ------------------------------------------------------------------ families


def test_the_paper_families_are_registered() -> None:
    assert set(KINDS) <= set(families())


def test_a_new_family_is_one_function(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(generators, "_FAMILIES", dict(generators._FAMILIES))

    @register_family("single_ball")
    def single_ball(spec: ScenarioSpec, rng: np.random.Generator) -> Scene | None:
        start, goal = sample_endpoints(spec, rng)
        centre = 0.5 * (start + goal)
        return make_scene(spec, start, goal, [(centre, float(rng.uniform(1.0, 2.0)))], [])

    assert "single_ball" in families()
    spec = ScenarioSpec(size=40.0, kind="single_ball", seed=5)
    scene = generate(spec)
    assert len(scene.spheres) == 1 and scene.meta["kind"] == "single_ball"
    assert generate(spec) == scene


def test_a_family_that_never_succeeds_raises(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(generators, "_FAMILIES", dict(generators._FAMILIES))
    calls = []

    @register_family("walled")
    def walled(spec: ScenarioSpec, rng: np.random.Generator) -> Scene | None:
        calls.append(1)
        return None if len(calls) % 2 else plate_scene(None)

    with pytest.raises(GenerationError, match=r"^kind 'walled': no feasible scene in 6"):
        generate(ScenarioSpec(size=40.0, kind="walled", max_attempts=6))
    assert len(calls) == 6
    assert issubclass(GenerationError, ValueError)  # the CLI reports it as bad input


def test_the_generator_refuses_sizes_its_grid_cannot_hold() -> None:
    from nanonav.world.generators import MAX_GENERATE_SIZE_MM

    with pytest.raises(ValueError, match=r"size: must be <= 500 mm"):
        ScenarioSpec(size=MAX_GENERATE_SIZE_MM * 2)
    assert ScenarioSpec(size=MAX_GENERATE_SIZE_MM).size == 500.0
