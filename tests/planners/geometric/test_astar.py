"""A*: exact optima on hand-built grids, no_path when sealed, exact clearance of final paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanonav.planners import make_planner
from nanonav.planners.geometric.astar import AStarConfig, AStarPlanner
from nanonav.planners.grid import grid_search
from nanonav.world.costfield import W_SCALE as _W_SCALE
from nanonav.world.costfield import goal_field as _goal_field
from nanonav.world.geometry import path_clearance
from nanonav.world.scenes import Box, Scene

R2, R3 = math.sqrt(2.0), math.sqrt(3.0)


def _cost(idx: np.ndarray, res: float = 1.0) -> float:
    return float(np.linalg.norm(np.diff(idx, axis=0), axis=-1).sum() * res)


def test_empty_grid_optimum_is_the_octile_distance():
    free = np.ones((6, 7, 8), dtype=bool)
    found, expanded, idx = grid_search(free, (0, 0, 0), (5, 3, 1), resolution=0.5)
    assert found
    # sorted offsets 1 <= 3 <= 5: one 3D diagonal, two 2D diagonals, two straight moves.
    assert _cost(idx, 0.5) == pytest.approx(0.5 * (R3 + 2 * R2 + 2))
    np.testing.assert_array_equal(idx[0], [0, 0, 0])
    np.testing.assert_array_equal(idx[-1], [5, 3, 1])
    assert np.all(np.abs(np.diff(idx, axis=0)).max(axis=1) == 1)  # 26-connected steps
    # The consistent heuristic with ties broken towards the goal expands only the path.
    assert expanded == len(idx)


def test_wall_with_a_gap_forces_the_known_detour():
    # A wall across x = 2 spanning all y, z except the single cell (2, 4, 0).
    free = np.ones((5, 5, 1), dtype=bool)
    free[2, :, :] = False
    free[2, 4, 0] = True
    found, _, idx = grid_search(free, (0, 0, 0), (4, 0, 0))
    assert found
    # Best route: (0,0) -> (2,4) is 2 diagonals + 2 straight moves (staying at x <= 1 until
    # the gap), then the mirror image down to (4,0).
    assert _cost(idx) == pytest.approx(2 * (2 * R2 + 2))
    assert tuple(idx[len(idx) // 2]) == (2, 4, 0)


def _dijkstra(free: np.ndarray, start: tuple, goal: tuple) -> float:
    """Reference: plain Dijkstra over the same 26-connected graph (inf when unreachable)."""
    return _dijkstra_all(free, start).get(goal, np.inf)


def _dijkstra_all(free: np.ndarray, start: tuple) -> dict:
    """Reference: exact 26-connected distances from ``start`` to every node it reaches."""
    import heapq

    steps = [np.array(d) - 1 for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)]
    dist = {start: 0.0}
    heap = [(0.0, start)]
    done = set()
    while heap:
        d, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        for step in steps:
            v = tuple(int(x) for x in np.array(u) + step)
            if min(v) < 0 or any(x >= n for x, n in zip(v, free.shape, strict=True)):
                continue
            nd = d + float(np.linalg.norm(step))
            if free[v] and nd < dist.get(v, np.inf):
                dist[v] = nd
                heapq.heappush(heap, (nd, v))
    return dist


@pytest.mark.parametrize("switch_after", [-1, 0, 5])  # octile only; goal-field heuristic
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_3d_grids_match_brute_force_dijkstra(seed, switch_after):
    rng = np.random.default_rng(seed)
    free = rng.random((7, 8, 6)) > 0.35
    start, goal = (0, 0, 0), (6, 7, 5)
    free[start] = free[goal] = True
    found, _, idx = grid_search(free, start, goal, switch_after=switch_after)
    best = _dijkstra(free, start, goal)
    assert found == np.isfinite(best)
    if found:
        assert _cost(idx) == pytest.approx(best, abs=1e-9)
        assert all(free[tuple(i)] for i in idx)
        assert np.all(np.abs(np.diff(idx, axis=0)).max(axis=1) == 1)


@pytest.mark.parametrize("truncated", [False, True])
@pytest.mark.parametrize("seed", [4, 5])
def test_goal_field_heuristic_is_admissible_consistent_and_tight(seed, truncated):
    # The goal-side field that A* switches to on floods: never above the true cost to go,
    # never dropping by more than an edge's cost across that edge, and within 0.1 % (up to
    # the start's cost to go, where the truncated flood stops).
    rng = np.random.default_rng(seed)
    inner = rng.random((8, 7, 9)) > 0.4
    goal = (6, 5, 7)
    inner[goal] = True
    free = np.zeros((10, 9, 11), dtype=bool)  # blocked outer layer, as the kernel needs
    free[1:-1, 1:-1, 1:-1] = inner
    g = tuple(x + 1 for x in goal)
    res = 0.5
    truth = _dijkstra_all(free, g)  # the graph is undirected: distances from = to the goal
    # Stop (if truncated) at the connected node whose cost to go is the median one.
    start = sorted(truth, key=lambda x: (truth[x], x))[len(truth) // 2]
    stop = int(np.ravel_multi_index(start, free.shape)) if truncated else -1
    field = _goal_field(free, int(np.ravel_multi_index(g, free.shape)), stop)
    field = field.reshape(free.shape)
    h = np.where(field >= 0, res * field / _W_SCALE, -1.0)  # mm, as the search reads it
    reach = truth[start] if truncated else np.inf
    for node in np.ndindex(free.shape):
        if node in truth:
            assert h[node] <= res * truth[node] + 1e-12
            assert h[node] >= 0.999 * res * min(truth[node], reach)
        elif not truncated:
            assert h[node] < 0  # not connected to the goal
    steps = [np.array(d) - 1 for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)]
    for u in truth:
        for step in steps:
            v = tuple(int(x) for x in np.array(u) + step)
            if free[v]:
                assert h[u] <= res * float(np.linalg.norm(step)) + h[v] + 1e-12


def test_unreachable_goal_and_blocked_endpoints_give_no_path():
    free = np.ones((5, 5, 5), dtype=bool)
    free[2] = False
    assert grid_search(free, (0, 0, 0), (4, 4, 4))[0] is False
    assert grid_search(free, (0, 0, 0), (4, 4, 4), switch_after=0)[0] is False
    assert grid_search(free, (2, 0, 0), (4, 4, 4))[0] is False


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
