"""The planner interface: registry, path helpers, the exact clearance checker and smoothing."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.planners import (
    Execution,
    PlanResult,
    available_planners,
    count_waypoints,
    make_planner,
    merge_collinear,
    path_length,
    solve,
)
from nanonav.planners.api import Planner
from nanonav.planners.paths import ClearanceChecker, cut_corners, shortcut, smooth_path
from nanonav.world.geometry import path_clearance, segment_distance, segment_wall_clearance
from nanonav.world.scenes import Box, Scene, Sphere


def test_registry_lists_classical_planners_and_rejects_unknown_names():
    names = available_planners()
    assert {"astar", "rrtstar", "apf"} <= set(names)
    for name in ("astar", "rrtstar", "apf"):
        planner = make_planner(name)
        assert isinstance(planner, Planner)
        assert planner.name == name and planner.closed_loop is False
    with pytest.raises(ValueError, match=r"planner: unknown planner 'nope' \(choose from .*astar"):
        make_planner("nope")


def test_path_length_and_waypoints_merge_collinear_runs():
    p = np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2], [2, 2, 2], [2, 5, 2], [2, 6, 2], [0, 6, 2.0]])
    assert path_length(p) == pytest.approx(2 * np.sqrt(3) * 1 + 4 + 2)
    merged = merge_collinear(p)
    np.testing.assert_array_equal(merged, [[0, 0, 0], [2, 2, 2], [2, 6, 2], [0, 6, 2]])
    assert count_waypoints(p) == 4
    assert count_waypoints(p[:1]) == 1
    # A reversal is a real vertex, not a straight run.
    assert count_waypoints([[0, 0, 0], [1, 0, 0], [0.5, 0, 0]]) == 3


def _random_scene(rng: np.random.Generator) -> Scene:
    n_s, n_b = rng.integers(0, 6, size=2)
    spheres = tuple(Sphere(tuple(rng.uniform(0, 100, 3).tolist()), float(rng.uniform(1, 10)))
                    for _ in range(n_s))
    boxes = []
    for _ in range(n_b):
        lo = rng.uniform(0, 90, 3)
        boxes.append(Box(tuple(lo.tolist()), tuple((lo + rng.uniform(0.01, 20, 3)).tolist())))
    return Scene((100.0,) * 3, spheres, tuple(boxes), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def test_clearance_kernel_matches_the_world_geometry_on_random_segments():
    rng = np.random.default_rng(7)
    for _ in range(60):
        scene = _random_scene(rng)
        checker = ClearanceChecker(scene, 2.0)
        a = rng.uniform(-5, 105, (40, 3))
        b = a + rng.normal(0, rng.choice([0.01, 3.0, 40.0]), (40, 3))
        b[:4] = a[:4]  # points
        b[4:8, 1:] = a[4:8, 1:]  # axis-parallel
        ref = np.minimum(segment_distance(a, b, scene.obstacles()),
                         segment_wall_clearance(a, b, scene.size))
        np.testing.assert_allclose(checker.segment_clearance(a, b), ref, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(checker.segments_clear(a, b), ref >= 2.0 + 1e-8)


def test_shortcut_and_smoothing_keep_clearance_and_never_lengthen(sphere_scene):
    checker = ClearanceChecker(sphere_scene, 2.0)
    # A clear but wasteful detour around the sphere (over the top, in many small steps).
    s, g = sphere_scene.start_array, sphere_scene.goal_array
    top = np.array([25.0, 25.0, 40.0])
    detour = np.vstack([np.linspace(s, top, 20), np.linspace(top, g, 20)[1:]])
    assert checker.path_ok(detour)
    short = shortcut(detour, checker)
    smooth = smooth_path(detour, checker)
    cut = cut_corners(short, checker)
    for p in (short, smooth, cut):
        assert path_clearance(p, sphere_scene.obstacles(), sphere_scene.size) >= 2.0
        np.testing.assert_array_equal(p[0], s)
        np.testing.assert_array_equal(p[-1], g)
    assert path_length(smooth) <= path_length(cut) <= path_length(short) <= path_length(detour)
    assert path_length(smooth) < 0.97 * path_length(detour)


def test_solve_is_deterministic_per_seed_and_executes_classical_plans(sphere_scene):
    planner = make_planner("rrtstar", max_iterations=300, time_budget_s=None)
    a = solve(planner, sphere_scene, seed=3)
    b = solve(planner, sphere_scene, seed=3)
    assert isinstance(a.plan, PlanResult) and isinstance(a.execution, Execution)
    np.testing.assert_array_equal(a.plan.path, b.plan.path)
    np.testing.assert_array_equal(a.execution.trajectory, b.execution.trajectory)
    assert a.execution.success and a.execution.reason == "goal"


def test_solve_reports_a_failed_plan_without_flying(sealed_scene):
    out = solve(make_planner("astar"), sealed_scene, seed=0)
    assert not out.plan.success and out.plan.reason == "no_path"
    assert out.execution.reason == "no_path" and out.execution.steps == 0
    np.testing.assert_array_equal(out.execution.trajectory, [sealed_scene.start])
