"""``sipp``: on random constructed crossings where a mover runs into the static A* plan, the
safe-interval plan keeps clear of every mover (in the plan and in the flight) and reaches the
goal; it refuses knowledge without the movers' laws."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.planners import make_planner, solve
from nanonav.planners.closed_loop.sipp import SippConfig, SippGrid
from nanonav.planners.geometric.astar import AStarConfig
from nanonav.world.conditions.movers import LinearMotion, Mover, mover_position
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene
from nanonav.world.sensing import Sensing

SIZE = (60.0, 30.0, 30.0)


def crossing(rng: np.random.Generator) -> Scene:
    """A straight run along x with one mover crossing the line (along y or z) at about the
    time the robot passes there at full speed."""
    x = float(rng.uniform(22.0, 38.0))
    speed = float(rng.uniform(0.2, 0.5))
    radius = float(rng.uniform(3.0, 5.0))
    t_hit = (x - 5.0) / 1.0 + float(rng.uniform(-2.0, 4.0))
    axis = int(rng.integers(1, 3))
    sign = float(rng.choice([-1.0, 1.0]))
    centre = np.array([x, 15.0, 15.0])
    centre[axis] -= sign * speed * t_hit  # on the line at t_hit
    centre[axis] = float(np.clip(centre[axis], radius, SIZE[axis] - radius))
    velocity = np.zeros(3)
    velocity[axis] = sign * speed
    mover = Mover(tuple(centre.tolist()), radius, LinearMotion(tuple(velocity.tolist())))
    return Scene(size=SIZE, spheres=(), boxes=(), start=(5.0, 15.0, 15.0),
                 goal=(55.0, 15.0, 15.0), movers=(mover,))


def _mover_gap(scene: Scene, times: np.ndarray, points: np.ndarray) -> float:
    """Smallest distance from the points (at their times) to a mover's surface, mm."""
    gaps = [np.linalg.norm(points - mover_position(m, times, scene.size_array), axis=1)
            - m.radius for m in scene.movers]
    return float(np.min(gaps))


def test_sipp_never_collides_where_a_static_plan_does() -> None:
    rng = np.random.default_rng(11)
    tested = 0
    for _ in range(12):
        scene = crossing(rng)
        static = solve(make_planner("astar"), scene, seed=0, sensing=Sensing("full"))
        if static.execution.reason != "collision":
            continue  # the mover missed the static plan: not a test of sipp
        tested += 1
        out = solve(make_planner("sipp"), scene, seed=0, sensing=Sensing("full"))
        assert out.execution.reason == "goal", (scene.movers, out.execution.reason)
        traj = out.execution.trajectory
        assert _mover_gap(scene, np.arange(len(traj)) * 1.0, traj) > 0.0
        assert out.plan.info["failed_plans"] == 0
    assert tested >= 4


def test_a_timed_plan_keeps_its_margin_from_the_movers() -> None:
    """The plan itself (sampled every 0.1 s) stays at least d_safe + slack from every mover:
    the safe intervals are conservative over each bin and over each move."""
    rng = np.random.default_rng(5)
    cfg = SippConfig()
    for _ in range(4):
        scene = crossing(rng)
        grid = SippGrid(scene, AStarConfig(), cfg, PhysicsParams())  # full: the scene itself
        plan = grid.timed_path(scene.start_array, 0.0)
        assert plan is not None
        t = np.arange(0.0, plan.times[-1], 0.1)
        pts = np.stack([plan.at(x) for x in t])
        assert _mover_gap(scene, t, pts) >= 2.0 + cfg.slack_mm - 1e-9
        np.testing.assert_allclose(plan.points[-1], scene.goal_array)
        assert np.all(np.diff(plan.times) >= -1e-12)


def test_sipp_refuses_map_and_local_knowledge() -> None:
    scene = crossing(np.random.default_rng(0))
    for level in ("map", "local"):
        out = solve(make_planner("sipp"), scene, seed=0, sensing=Sensing(level))
        assert out.plan.reason == "no_path"
        assert "sipp needs 'full'" in out.plan.info["refused"]


def test_sipp_config_errors_name_the_field() -> None:
    with pytest.raises(ValueError, match="speed_fraction"):
        make_planner("sipp", speed_fraction=1.5)
    with pytest.raises(ValueError, match="bin_s"):
        SippConfig(bin_s=0.0)
