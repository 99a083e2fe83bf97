"""The grid-search toolkit: A*'s compiled search finds exact optima on hand-built grids (against
brute-force Dijkstra), its goal-field heuristic is admissible and consistent, a sealed goal is
not found; the move table and the endpoint rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanonav.planners.grid import MOVES, SCALE, endpoint_node, grid_search, move_table
from nanonav.planners.paths import ClearanceChecker
from nanonav.world.costfield import W_SCALE as _W_SCALE
from nanonav.world.costfield import goal_field as _goal_field
from nanonav.world.grids import inflated_grid
from nanonav.world.scenes import Scene, Sphere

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


def test_move_table_reverses_and_rounds_lengths_up():
    offs, length, unit = move_table(12, 4, 0.5)
    np.testing.assert_array_equal(MOVES[::-1], -MOVES)  # move 25 - q reverses move q
    np.testing.assert_array_equal(offs, MOVES @ np.array([12, 4, 1]))
    exact = 0.5 * np.linalg.norm(MOVES, axis=1)
    assert np.all(length >= SCALE * exact) and np.all(length - SCALE * exact < 1.0)
    np.testing.assert_allclose(unit * np.linalg.norm(MOVES, axis=1)[:, None], MOVES)


def test_endpoint_node_is_the_nearest_free_node_joined_by_a_clear_hop():
    scene = Scene((20.0,) * 3, (Sphere((10.0, 10.0, 10.0), 3.0),), (), (4.6, 10.0, 10.0),
                  (15.0, 15.0, 15.0))
    checker = ClearanceChecker(scene, 2.0)
    grid = inflated_grid(scene, 2.0, 1.0)
    node = endpoint_node(scene.start_array, grid, checker)
    assert grid.blocked[5, 10, 10]  # the nearest node lies in the sphere's inflation
    assert node == (4, 10, 10) and not grid.blocked[node]
    hop = np.stack([scene.start_array, grid.position(np.array([node]))[0]])
    assert checker.path_ok(hop)
    # Every free node of the 4^3 block that is nearer is either blocked by the inflation or
    # not joined by a clear hop.
    d = np.linalg.norm(grid.position(np.array([node]))[0] - scene.start_array)
    base = np.floor(scene.start_array).astype(int) - 1
    for off in np.ndindex(4, 4, 4):
        other = tuple(base + off)
        q = grid.position(np.array([other]))[0]
        if np.linalg.norm(q - scene.start_array) < d - 1e-12 and not grid.blocked[other]:
            assert not checker.path_ok(np.stack([scene.start_array, q]))
    # Inside an obstacle's inflation, with every node around blocked: none.
    assert endpoint_node(np.array([10.0, 10.0, 13.5]), grid, checker) is None
