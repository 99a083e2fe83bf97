"""The path tracker flies plans under the physics: to the goal along a clear path, into an
obstacle along a path through it, into the step and energy limits, the same per seed."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.planners import make_planner, solve
from nanonav.planners.tracker import TrackerConfig
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene, Sphere

NOISY = PhysicsParams(disturbance_d=2e-3)


class _Straight:
    name = "straight"
    closed_loop = False
    knowledge = ("full", "map")

    def plan(self, scene, *, seed=None, budget=None):
        from nanonav.planners import PlanResult

        path = np.stack([scene.start_array, scene.goal_array])
        return PlanResult(self.name, True, "goal", path, 0.0, 2, 2, {})


def test_straight_path_reaches_the_goal(empty_scene):
    ex = solve(_Straight(), empty_scene, seed=0).execution
    assert ex.success and ex.reason == "goal"
    np.testing.assert_array_equal(ex.trajectory[0], empty_scene.start)
    assert ex.steps == len(ex.trajectory) - 1 > 0
    assert np.linalg.norm(ex.trajectory[-1] - empty_scene.goal) < 2.0
    assert ex.path_length_mm <= 1.03 * empty_scene.straight_distance
    assert ex.feasible_fraction == 1.0  # the tracker never asks beyond the drive limit
    assert 0.0 < ex.energy_left < 1.0 and ex.near_fraction == 0.0
    # One physics step moves at most v_max dt (plus negligible Brownian motion).
    step = np.linalg.norm(np.diff(ex.trajectory, axis=0), axis=-1)
    assert step.max() <= PhysicsParams().v_max * 1.0 + 1e-3


def test_path_routed_through_an_obstacle_ends_in_collision():
    scene = Scene((50.0,) * 3, (Sphere((25.0, 25.0, 25.0), 5.0),), (), (8.0, 8.0, 8.0),
                  (42.0, 42.0, 42.0))
    ex = solve(_Straight(), scene, seed=0).execution
    assert not ex.success and ex.reason == "collision"
    # It stopped at the sphere, not before: the last step touches it.
    assert np.linalg.norm(ex.trajectory[-1] - 25.0) <= 5.0 + 1.0


def test_step_and_energy_limits_end_in_timeout_and_energy(empty_scene):
    short = solve(_Straight(), empty_scene, seed=0, physics=PhysicsParams(step_limit_lengths=0.2))
    assert not short.execution.success and short.execution.reason == "timeout"
    assert short.execution.steps == PhysicsParams(step_limit_lengths=0.2).step_limit(50.0)
    poor = solve(_Straight(), empty_scene, seed=0, physics=PhysicsParams(budget_lengths=0.3))
    assert poor.execution.reason == "energy" and poor.execution.energy_left == 0.0


def test_reproducible_per_seed_under_disturbance_noise(empty_scene):
    a, b, c = (solve(_Straight(), empty_scene, seed=s, physics=NOISY).execution
               for s in (3, 3, 4))
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    assert not np.array_equal(a.trajectory, c.trajectory)
    assert a.success and c.success


def test_astar_plans_fly_to_the_goal_at_most_3_percent_longer(generated_scenes, sphere_scene):
    planner = make_planner("astar")
    for scene in [*generated_scenes, sphere_scene]:
        out = solve(planner, scene, seed=0)
        assert out.execution.success, (scene.meta, out.execution.reason)
        assert out.execution.path_length_mm <= 1.03 * out.plan.length_mm
        assert out.execution.min_clearance_mm > 0.0


def test_bad_tracker_config_names_the_field():
    with pytest.raises(ValueError, match="lookahead_mm"):
        TrackerConfig(lookahead_mm=0.0)
