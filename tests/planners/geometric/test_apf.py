"""APF: reaches the goal where the field leads there, escapes a local minimum, fails with a
reason where it cannot, and is reproducible per seed."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.planners import make_planner
from nanonav.planners.geometric.apf import APFConfig, APFPlanner
from nanonav.world.geometry import path_clearance
from nanonav.world.scenes import Box, Scene


def _clear(result, scene) -> bool:
    return path_clearance(result.path, scene.obstacles(), scene.size) >= 2.0


def test_straight_to_the_goal_in_free_space(empty_scene):
    r = make_planner("apf").plan(empty_scene, seed=0)
    assert r.success and r.reason == "goal" and r.info["escapes"] == 0
    np.testing.assert_array_equal(r.path[0], empty_scene.start)
    np.testing.assert_array_equal(r.path[-1], empty_scene.goal)
    assert r.length_mm == pytest.approx(empty_scene.straight_distance, rel=1e-6)


def test_escapes_the_local_minimum_in_front_of_a_sphere(sphere_scene):
    # Start, sphere centre and goal are collinear: the field's minimum sits right before the
    # sphere, so the descent alone stalls there.
    r = make_planner("apf").plan(sphere_scene, seed=0)
    assert r.success, r.info
    assert r.info["escapes"] >= 1
    assert _clear(r, sphere_scene)
    np.testing.assert_array_equal(r.path[-1], sphere_scene.goal)


def test_gives_up_with_a_reason_when_the_goal_is_sealed(sealed_scene):
    r = APFPlanner(APFConfig(max_escapes=3)).plan(sealed_scene, seed=0)
    assert not r.success and r.reason == "no_path"
    assert "local minimum" in r.info["detail"] or "budget" in r.info["detail"]
    assert _clear(r, sealed_scene)  # even the partial trail keeps d_safe
    np.testing.assert_array_equal(r.path[0], sealed_scene.start)


def test_flat_plate_met_head_on_is_passed():
    # A plate square to the start-goal line: the minimum sits at its centre.
    plate = (Box((20.0, 12.0, 12.0), (21.0, 28.0, 28.0)),)
    scene = Scene((40.0,) * 3, (), plate, (8.0, 20.0, 20.0), (34.0, 20.0, 20.0))
    r = make_planner("apf").plan(scene, seed=1)
    assert r.success, r.info
    assert r.info["escapes"] >= 1 and _clear(r, scene)


def test_deep_pocket_defeats_it_and_it_says_why():
    # A cup open away from the goal with the start inside: the classic APF trap. The planner
    # is allowed to fail; it must fail cleanly, with a reason and a clear partial trail.
    cup = (Box((20.0, 10.0, 10.0), (22.0, 30.0, 30.0)),  # floor, between start and goal
           Box((10.0, 8.0, 10.0), (22.0, 10.0, 30.0)), Box((10.0, 30.0, 10.0), (22.0, 32.0, 30.0)),
           Box((10.0, 8.0, 8.0), (22.0, 32.0, 10.0)), Box((10.0, 8.0, 30.0), (22.0, 32.0, 32.0)))
    scene = Scene((40.0,) * 3, (), cup, (16.0, 20.0, 20.0), (34.0, 20.0, 20.0))
    r = make_planner("apf").plan(scene, seed=1)
    assert not r.success and r.reason == "no_path"
    assert r.info["escapes"] >= 1 and r.info["detail"]
    assert _clear(r, scene)
    assert make_planner("astar").plan(scene).success  # the scene itself is solvable


def test_same_seed_same_path(sphere_scene):
    a = make_planner("apf").plan(sphere_scene, seed=5)
    b = make_planner("apf").plan(sphere_scene, seed=5)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.info["trail_length_mm"] == b.info["trail_length_mm"]


def test_bad_config_names_the_field():
    with pytest.raises(ValueError, match="step_mm"):
        APFConfig(step_mm=0.0)
