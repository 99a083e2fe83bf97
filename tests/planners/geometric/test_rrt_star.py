"""RRT*: tree invariants after rewiring, monotone cost, determinism, agreement with A*."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.planners import make_planner
from nanonav.planners.geometric.rrt_star import RRTStarConfig, RRTStarPlanner
from nanonav.planners.paths import ClearanceChecker
from nanonav.world.geometry import path_clearance


def _rrt(iterations: int, **kw) -> RRTStarPlanner:
    return RRTStarPlanner(RRTStarConfig(max_iterations=iterations, time_budget_s=None, **kw))


def test_tree_costs_are_parent_cost_plus_edge_after_rewiring(sphere_scene):
    r = _rrt(600, keep_tree=True).plan(sphere_scene, seed=1)
    tree = r.info["tree"]
    assert r.info["rewires"] > 0  # the invariant is only interesting after rewiring
    assert tree.parent[0] == -1 and tree.cost[0] == 0.0
    child = np.arange(1, len(tree.parent))
    par = tree.parent[child]
    assert np.all((par >= 0) & (par < child.max() + 1))
    edge = np.linalg.norm(tree.pos[child] - tree.pos[par], axis=-1)
    np.testing.assert_allclose(tree.cost[child], tree.cost[par] + edge, rtol=0, atol=1e-9)
    # Every tree edge keeps d_safe (checked exactly).
    checker = ClearanceChecker(sphere_scene, 2.0)
    assert np.all(checker.segment_clearance(tree.pos[par], tree.pos[child]) >= 2.0)
    # The tree is a tree: following parents from any vertex reaches the root.
    for v in range(len(tree.parent)):
        hops = 0
        while v != 0:
            v = tree.parent[v]
            hops += 1
            assert hops < len(tree.parent)


def test_cost_never_rises_with_more_budget(sphere_scene):
    costs = [_rrt(n).plan(sphere_scene, seed=4).info["tree_cost_mm"] for n in (150, 400, 900)]
    assert costs[0] >= costs[1] >= costs[2]
    history = _rrt(900).plan(sphere_scene, seed=4).info["cost_history"]
    values = [c for _, c in history]
    assert values == sorted(values, reverse=True) and values[-1] == costs[2]


def test_same_seed_same_tree_and_path(sphere_scene):
    a = _rrt(300).plan(sphere_scene, seed=9)
    b = _rrt(300).plan(sphere_scene, seed=9)
    c = _rrt(300).plan(sphere_scene, seed=10)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.nodes == b.nodes and a.info["tree_cost_mm"] == b.info["tree_cost_mm"]
    assert a.info["tree_cost_mm"] != c.info["tree_cost_mm"]


def test_agrees_with_astar_around_a_sphere(sphere_scene):
    astar = make_planner("astar").plan(sphere_scene)
    rrt = _rrt(1500).plan(sphere_scene, seed=2)
    assert rrt.success
    # The tree's own cost is near the optimum; smoothing brings it closer still.
    assert rrt.info["tree_cost_mm"] <= 1.05 * astar.length_mm
    assert rrt.length_mm == pytest.approx(astar.length_mm, rel=0.03)


def test_empty_workspace_gives_the_straight_line_like_astar(empty_scene):
    rrt = _rrt(50).plan(empty_scene, seed=0)
    astar = make_planner("astar").plan(empty_scene)
    assert rrt.success and rrt.info["first_solution_iteration"] == 0
    assert rrt.length_mm == pytest.approx(empty_scene.straight_distance)
    assert rrt.length_mm == pytest.approx(astar.length_mm, rel=1e-9)


def test_paths_are_exact_clear_and_end_at_the_goal(generated_scenes):
    planner = _rrt(6000)  # one of these scenes has a narrow passage found after ~3600
    for i, scene in enumerate(generated_scenes):
        r = planner.plan(scene, seed=i)
        assert r.success, scene.meta
        np.testing.assert_array_equal(r.path[0], scene.start)
        np.testing.assert_array_equal(r.path[-1], scene.goal)
        assert path_clearance(r.path, scene.obstacles(), scene.size) >= 2.0
        assert r.nodes >= 1 and r.info["first_solution_time_s"] is not None


def test_sealed_goal_is_no_path_within_the_budget(sealed_scene):
    r = _rrt(200).plan(sealed_scene, seed=0)
    assert not r.success and r.reason == "no_path"
    assert r.info["iterations"] == 200 and "budget" in r.info["detail"]


def test_time_budget_stops_the_search(sphere_scene):
    r = make_planner("rrtstar").plan(sphere_scene, seed=0, budget=0.05)
    assert r.planning_time_s < 1.0 and r.success


def test_bad_config_names_the_field():
    with pytest.raises(ValueError, match="goal_bias"):
        RRTStarConfig(goal_bias=1.5)
    with pytest.raises(ValueError, match="budget"):
        RRTStarConfig(max_iterations=None, time_budget_s=None)
