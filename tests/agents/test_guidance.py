"""Guidance features: the cost to go over what the navigator knows, read at the robot."""

from __future__ import annotations

from itertools import pairwise

import numpy as np

from nanonav.agents.guidance import Guidance
from nanonav.planners import make_planner
from nanonav.world import knowledge
from nanonav.world.scenes import Box, Scene

OPEN = Scene((40.0,) * 3, (), (), (5.0, 8.0, 6.0), (34.0, 30.0, 33.0))
# A plate across the straight line, open on the +y side only.
WALL = Scene((40.0,) * 3, (), (Box((18.0, 0.0, 0.0), (22.0, 30.0, 40.0)),), (8.0, 10.0, 20.0),
             (32.0, 10.0, 20.0))


def test_in_open_water_the_descent_points_at_the_goal_and_the_cost_falls_to_zero():
    g = Guidance(knowledge.view(OPEN, "map"))
    direction, remaining = g.features(OPEN.start_array)
    to_goal = OPEN.goal_array - OPEN.start_array
    assert remaining == 1.0
    assert direction @ to_goal / np.linalg.norm(to_goal) > 0.75  # the nearest of 26 directions
    _, near = g.features(OPEN.goal_array - 0.1 * to_goal)
    assert 0.0 < near < 0.2
    d, at_goal = g.features(OPEN.goal_array)
    assert at_goal == 0.0 and not d.any()


def test_behind_a_wall_the_descent_goes_round_it_and_falls_along_a_star_path():
    g = Guidance(knowledge.view(WALL, "map"))
    direction, _ = g.features(WALL.start_array)
    assert direction[1] > 0.5  # round the open side, not into the plate (straight is +x)
    path = make_planner("astar").plan(WALL, seed=0).path
    pts = np.concatenate([np.linspace(a, b, 12, endpoint=False) for a, b in pairwise(path)])
    remaining = np.array([g.features(p)[1] for p in pts])
    assert remaining[0] == 1.0 and remaining[-1] < 0.1
    assert np.all(np.diff(remaining) <= 0.02)  # falls along the shortest way (grid rounding)


def test_at_local_knowledge_the_field_changes_only_when_the_sensors_see_the_wall():
    view = knowledge.view(WALL, "local", sense_range_mm=5.0)
    g = Guidance(view)
    blind, _ = g.features(WALL.start_array)
    assert blind[0] > 0.8  # the wall is not known yet: straight at the goal
    assert not g.refresh(WALL.start_array)  # nothing new in range
    assert g.refresh(np.array([15.0, 10.0, 20.0]))  # 3 mm from the plate: it is seen
    seen, remaining = g.features(np.array([15.0, 10.0, 20.0]))
    assert seen[1] > 0.5 and remaining > 0.5  # now round the open side, still far to go
    map_view = Guidance(knowledge.view(WALL, "map"))
    assert len(view.scene.boxes) == 1 and map_view.start_cost >= g.start_cost
