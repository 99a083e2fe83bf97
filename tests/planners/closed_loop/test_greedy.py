"""The greedy look-ahead baseline: registry, safety, determinism, and where it must fail."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.planners import Execution, available_planners, make_planner, solve
from nanonav.planners.closed_loop.greedy import MODES, GreedyConfig, GreedyPlanner
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.geometry import Obstacles, path_clearance, segment_distance
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Box, Scene, Sphere

L = 60.0
START, GOAL = (8.0, 30.0, 30.0), (52.0, 30.0, 30.0)


def trap_scene() -> Scene:
    """A square cup (bottom plate and four side walls) on the start-goal line, its bottom
    between the robot and the goal and its mouth facing the start."""
    boxes = (
        Box((36.0, 18.0, 18.0), (38.0, 42.0, 42.0)),  # bottom, facing the goal
        Box((24.0, 18.0, 18.0), (36.0, 20.0, 42.0)),
        Box((24.0, 40.0, 18.0), (36.0, 42.0, 42.0)),
        Box((24.0, 20.0, 18.0), (36.0, 40.0, 20.0)),
        Box((24.0, 20.0, 40.0), (36.0, 40.0, 42.0)),
    )
    return Scene((L, L, L), (), boxes, START, GOAL)


def empty_scene() -> Scene:
    return Scene((L, L, L), (), (), (6.0, 9.0, 12.0), (50.0, 41.0, 47.0))


def test_greedy_is_registered_as_a_closed_loop_planner() -> None:
    assert "greedy" in available_planners()
    planner = make_planner("greedy")
    assert planner.name == "greedy" and planner.closed_loop
    assert isinstance(planner, GreedyPlanner) and planner.config.horizon == 10
    assert make_planner("greedy", horizon=4).config.horizon == 4


@pytest.mark.parametrize(
    ("kwargs", "field"), [({"horizon": 0}, "horizon"), ({"margin_mm": -1.0}, "margin_mm")]
)
def test_bad_settings_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        GreedyConfig(**kwargs)


def test_succeeds_on_an_empty_scene_along_the_straight_line() -> None:
    sc = empty_scene()
    out = solve(make_planner("greedy"), sc, seed=0)
    ex, plan = out.execution, out.plan
    assert isinstance(ex, Execution) and plan.info["modes"]["approach"] > 0
    assert ex.success and ex.reason == "goal" and plan.success and plan.reason == "goal"
    assert np.array_equal(plan.path, ex.trajectory)
    assert np.allclose(ex.trajectory[0], sc.start)
    # The last step passes within the goal radius.
    last = segment_distance(ex.trajectory[-2:-1], ex.trajectory[-1:], _point(sc.goal))[0]
    assert last < PhysicsParams().goal_radius
    assert ex.steps == len(ex.trajectory) - 1 == plan.nodes
    assert ex.path_length_mm < 1.05 * sc.straight_distance
    assert 0.0 < ex.energy_left < 1.0 and ex.feasible_fraction == 1.0
    assert sum(plan.info["modes"].values()) == ex.steps
    assert plan.info["modes"]["approach"] == ex.steps  # nothing in the way
    assert plan.planning_time_s > 0.0 and plan.waypoints >= 2


def _point(p: tuple[float, float, float]) -> Obstacles:
    """A zero-radius sphere: segment_distance to it is the distance to the point."""
    return Obstacles.build([p], [0.0])


def test_flies_round_a_flat_plate_met_head_on() -> None:
    # A plate across the line is a local minimum of the goal distance: the sliding rule is what
    # gets the robot round it; the textbook greedy (slide=False) stalls in front of it.
    plate = Scene((L, L, L), (), (Box((29.0, 20.0, 20.0), (31.0, 40.0, 40.0)),), START, GOAL)
    out = solve(make_planner("greedy"), plate, seed=0)
    assert out.execution.success and out.plan.info["modes"]["slide"] > 0
    assert out.execution.min_clearance_mm >= 2.0 - 0.05
    stalled = solve(make_planner("greedy", slide=False), plate, seed=0)
    assert stalled.execution.reason == "timeout"
    assert stalled.execution.trajectory[-1][0] < 29.0 - 2.0 + 0.05  # stopped in front of it


def test_goes_round_a_sphere_with_clearance_d_safe() -> None:
    sc = Scene((L, L, L), (Sphere((30.0, 30.5, 30.0), 8.0),), (), START, GOAL)
    out = solve(make_planner("greedy"), sc, seed=1)
    assert out.execution.success
    assert out.execution.min_clearance_mm >= 2.0 - 0.05
    assert out.execution.path_length_mm < 1.3 * sc.straight_distance


def test_larger_margin_keeps_more_clearance() -> None:
    sc = Scene((L, L, L), (Sphere((30.0, 30.5, 30.0), 8.0),), (), START, GOAL)
    out = solve(make_planner("greedy", margin_mm=5.0), sc, seed=1)
    assert out.execution.success and out.plan.info["margin_mm"] == 5.0
    assert out.execution.min_clearance_mm >= 5.0 - 0.05


@pytest.mark.parametrize("kind", ["mixed", "rect", "porous", "fibre", "maze", "trap"])
def test_never_collides(kind: str) -> None:
    greedy = make_planner("greedy")
    for seed in range(2):
        sc = generate(ScenarioSpec(size=50.0, kind=kind, difficulty="difficult", seed=seed))
        out = solve(greedy, sc, seed=seed)
        ex = out.execution
        assert ex.reason != "collision"
        assert path_clearance(ex.trajectory, sc.obstacles(), sc.size) > 0.0
        if out.plan.info["modes"]["fallback"] == 0:  # every step was on a safe continuation
            assert ex.min_clearance_mm >= 2.0 - 0.05
        assert set(out.plan.info["modes"]) == set(MODES)


def test_same_seed_same_flight_and_seeds_differ() -> None:
    # A visible disturbance makes the seed matter.
    greedy = make_planner("greedy", physics=PhysicsParams(disturbance_d=0.01))
    sc = empty_scene()
    a = solve(greedy, sc, seed=7).execution
    b = solve(greedy, sc, seed=7).execution
    c = solve(greedy, sc, seed=8).execution
    assert np.array_equal(a.trajectory, b.trajectory) and a.energy_left == b.energy_left
    differ = a.trajectory.shape != c.trajectory.shape
    assert differ or not np.array_equal(a.trajectory, c.trajectory)


def test_fails_in_a_trap_that_astar_solves() -> None:
    sc = trap_scene()
    out = solve(make_planner("greedy"), sc, seed=0)
    ex = out.execution
    assert not ex.success and ex.reason == "timeout"
    assert ex.steps == PhysicsParams().step_limit(L)
    # It ends inside the cup, at its bottom: the local minimum.
    end = ex.trajectory[-1]
    assert 24.0 < end[0] < 36.0 and np.all(np.abs(end[1:] - 30.0) < 10.0)
    solved = solve(make_planner("astar"), sc, seed=0)
    assert solved.plan.success and solved.execution.success
