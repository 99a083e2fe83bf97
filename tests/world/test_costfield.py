"""The cost to go over a scene's grid: read anywhere, around obstacles, as A*'s field."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from nanonav.env.observations import guidance_values
from nanonav.planners import make_planner
from nanonav.world import knowledge
from nanonav.world.costfield import CostField, FieldCache, FieldConfig, RowFields
from nanonav.world.scenes import Box, Scene

OPEN = Scene((40.0,) * 3, (), (), (5.0, 8.0, 6.0), (34.0, 30.0, 33.0))
# A plate across the straight line, open on the +y side only.
WALL = Scene((40.0,) * 3, (), (Box((18.0, 0.0, 0.0), (22.0, 30.0, 40.0)),), (8.0, 10.0, 20.0),
             (32.0, 10.0, 20.0))
# A plate that seals the goal's half off completely.
SEALED = Scene((40.0,) * 3, (), (Box((18.0, 0.0, 0.0), (22.0, 40.0, 40.0)),), (8.0, 10.0, 20.0),
               (32.0, 10.0, 20.0))


def test_in_open_water_the_cost_is_the_distance_and_the_descent_points_at_the_goal():
    f = CostField(OPEN)
    rng = np.random.default_rng(0)
    p = rng.uniform(3.0, 37.0, (200, 3))
    cost, direction = f.read(p)
    straight = np.linalg.norm(OPEN.goal_array - p, axis=1)
    # Never below the straight line (less the goal node's offset), within 10 % above it: the
    # 26-connected grid overestimates off-axis routes by at most about 8 %.
    assert np.all(cost >= straight - f.resolution) and np.all(cost <= 1.1 * straight + 2.0)
    to_goal = (OPEN.goal_array - p) / straight[:, None]
    far = straight > 3.0
    assert np.all(np.einsum("ij,ij->i", direction[far], to_goal[far]) > 0.9)
    np.testing.assert_allclose(np.linalg.norm(direction, axis=1), 1.0, atol=1e-9)
    assert f.cost(OPEN.goal_array[None])[0] < f.resolution


def test_behind_a_wall_the_descent_goes_round_it_and_the_cost_falls_along_a_star_path():
    f = CostField(WALL)
    _, direction = f.read(WALL.start_array[None])
    assert direction[0, 1] > 0.5  # round the open side, not into the plate (straight is +x)
    assert f.start_cost > 1.5 * np.linalg.norm(WALL.goal_array - WALL.start_array)
    path = make_planner("astar").plan(WALL, seed=0).path
    pts = np.concatenate([np.linspace(a, b, 12, endpoint=False) for a, b in pairwise(path)])
    cost = f.cost(pts)
    remaining = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    remaining = remaining[-1] - remaining
    assert np.all(np.isfinite(cost))
    assert np.all(np.diff(cost) <= 0.5)  # falls along the shortest way (grid rounding)
    # A*'s smoothed path is a shortest route; the 26-connected grid's route bends at node
    # angles and keeps its inflated clearance, so the field is longer, by under 15 % of the
    # route's length anywhere along it (never shorter by more than a grid step).
    gap = cost - remaining
    assert np.all(gap >= -f.resolution) and np.all(gap <= 0.15 * remaining[0])


def test_a_sealed_goal_has_no_cost_and_no_direction_and_guidance_says_so():
    f = CostField(SEALED)
    cost, direction = f.read(SEALED.start_array[None])
    assert np.isinf(cost[0]) and not direction.any() and np.isinf(f.start_cost)
    g = guidance_values(cost, direction, np.array([f.start_cost]), SEALED.start_array[None],
                        SEALED.goal_array[None])
    np.testing.assert_array_equal(g, [[0.0, 0.0, 0.0, 1.0, 0.0]])


def test_guidance_values_are_progress_and_detour():
    f = CostField(WALL)
    p = np.stack([WALL.start_array, np.array([20.0, 34.0, 20.0]), WALL.goal_array])
    cost, direction = f.read(p)
    g = guidance_values(cost, direction, np.full(3, f.start_cost), p, np.tile(WALL.goal_array,
                                                                           (3, 1)))
    assert g[0, 3] == pytest.approx(1.0) and g[1, 3] < 0.7 and g[2, 3] < 0.05
    straight = np.linalg.norm(WALL.goal_array - p[0])
    assert g[0, 4] == pytest.approx(1.0 - straight / f.start_cost)  # the detour left
    assert g[0, 4] > 0.3 and g[1, 4] < g[0, 4]


def test_the_grid_coarsens_to_its_node_budget_and_the_cache_floods_each_scene_once():
    cfg = FieldConfig(max_nodes=4096)
    f = CostField(OPEN, cfg)
    assert np.prod(f.field.shape) <= 4096 and f.resolution > 1.0
    cache = FieldCache(cfg, size=2)
    rows = RowFields(3, cache)
    rows.assign(np.arange(3), [OPEN, WALL, OPEN], np.stack([OPEN.start_array, WALL.start_array,
                                                            OPEN.start_array]))
    assert cache.built == 2 and rows.fields[0] is rows.fields[2]
    p = np.stack([OPEN.start_array, WALL.start_array, OPEN.goal_array])
    cost, _ = rows.read(np.arange(3), p)
    np.testing.assert_allclose(cost, [CostField(OPEN, cfg).start_cost,
                                      CostField(WALL, cfg).start_cost,
                                      CostField(OPEN, cfg).cost(OPEN.goal_array[None])[0]])
    np.testing.assert_allclose(rows.start_cost, cost[[0, 1, 0]])


def test_at_local_knowledge_the_field_sees_only_what_was_sensed():
    view = knowledge.view(WALL, "local", sense_range_mm=5.0)
    blind = CostField(view.scene)
    _, d = blind.read(WALL.start_array[None])
    assert d[0, 0] > 0.8  # the wall is not known yet: straight at the goal
    seen = view.sense(np.array([15.0, 10.0, 20.0]))  # 3 mm from the plate
    assert len(seen.boxes) == 1
    _, d = CostField(seen).read(np.array([[15.0, 10.0, 20.0]]))
    assert d[0, 1] > 0.5  # now round the open side


@pytest.mark.parametrize("bad", [{"resolution_mm": 0.0}, {"max_nodes": 3}, {"d_safe": -1.0}])
def test_bad_field_settings_name_the_field(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        FieldConfig(**bad)
