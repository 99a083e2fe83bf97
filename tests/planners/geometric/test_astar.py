"""A*: no_path when sealed, exact clearance of final paths (the search itself: test_grid)."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.planners import make_planner
from nanonav.planners.geometric.astar import AStarConfig, AStarPlanner
from nanonav.world.geometry import path_clearance
from nanonav.world.scenes import Box, Scene


def test_goal_sealed_in_a_box_shell_is_no_path(sealed_scene):
    result = make_planner("astar").plan(sealed_scene)
    assert not result.success and result.reason == "no_path"
    assert "not connected" in result.info["detail"]
    np.testing.assert_array_equal(result.path, [sealed_scene.start])


def test_paths_keep_d_safe_under_the_exact_test(generated_scenes, sphere_scene):
    planner = make_planner("astar")
    for scene in [*generated_scenes, sphere_scene]:
        r = planner.plan(scene)
        assert r.success and r.reason == "goal", scene.meta
        np.testing.assert_array_equal(r.path[0], scene.start)
        np.testing.assert_array_equal(r.path[-1], scene.goal)
        assert path_clearance(r.path, scene.obstacles(), scene.size) >= 2.0
        assert r.waypoints == len(r.path) >= 2
        assert r.info["resolution_mm"] == 1.0
        # Smoothing only shortens the grid path.
        assert r.length_mm <= r.info["raw_length_mm"] + 1e-9


def test_goal_field_switch_keeps_the_grid_optimum(generated_scenes):
    # Switching heuristics on a flood changes which optimal path ties pick, never its cost.
    octile_only = AStarPlanner(AStarConfig(switch_after=-1))
    switched = AStarPlanner(AStarConfig(switch_after=0))
    for scene in generated_scenes:
        a, b = octile_only.plan(scene), switched.plan(scene)
        assert a.success and b.success
        assert not a.info["goal_field"] and b.info["goal_field"]
        assert b.info["raw_length_mm"] == pytest.approx(a.info["raw_length_mm"], abs=1e-9)
        assert path_clearance(b.path, scene.obstacles(), scene.size) >= 2.0


def test_raw_grid_path_is_already_clear(generated_scenes):
    # The grid inflation sqrt(d_safe^2 + 3 res^2 / 4) makes every grid edge d_safe-clear.
    planner = AStarPlanner(AStarConfig(smooth=False))
    for scene in generated_scenes:
        r = planner.plan(scene)
        assert r.success
        assert path_clearance(r.path, scene.obstacles(), scene.size) >= 2.0


def test_empty_workspace_gives_the_straight_line(empty_scene):
    r = make_planner("astar").plan(empty_scene)
    assert r.success and r.waypoints == 2
    assert r.length_mm == pytest.approx(empty_scene.straight_distance)


def test_resolution_coarsens_only_when_the_grid_is_too_big(sphere_scene):
    r = make_planner("astar", max_nodes=20_000).plan(sphere_scene)
    assert r.success
    res = r.info["resolution_mm"]
    assert res > 1.0
    assert np.prod(r.info["grid_shape"]) <= 20_000
    assert path_clearance(r.path, sphere_scene.obstacles(), sphere_scene.size) >= 2.0


def test_start_closer_than_d_safe_is_refused_cleanly():
    scene = Scene((30.0,) * 3, (), (Box((5.0, 0.0, 0.0), (6.0, 30.0, 30.0)),), (4.0, 15.0, 15.0),
                  (20.0, 15.0, 15.0))
    r = make_planner("astar").plan(scene)
    assert not r.success and r.reason == "no_path" and "d_safe" in r.info["detail"]


def test_deterministic(generated_scenes):
    planner = make_planner("astar")
    a, b = planner.plan(generated_scenes[0]), planner.plan(generated_scenes[0])
    np.testing.assert_array_equal(a.path, b.path)
    assert a.nodes == b.nodes


def test_bad_config_names_the_field():
    with pytest.raises(ValueError, match="resolution"):
        AStarConfig(resolution=0.0)
    with pytest.raises(TypeError):
        make_planner("astar", not_a_field=1)
