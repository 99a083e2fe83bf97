"""``sipp``: on random constructed crossings where a mover runs into the static A* plan, the
safe-interval plan keeps clear of every mover (in the plan and in the flight) and reaches the
goal; it refuses knowledge without the movers' laws."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.planners import make_planner, solve
from nanonav.planners.closed_loop.sipp import SippConfig, SippGrid
from nanonav.planners.geometric.astar import AStarConfig
from nanonav.world.conditions.movers import LinearMotion, Mover, OscillateMotion, mover_position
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


@pytest.mark.parametrize("period", [0.5, 1.0, 2.0])
def test_a_timed_plan_keeps_its_margin_from_an_oscillator_of_any_period(period: float) -> None:
    """The mover table follows the motion law, not a step's chord: an oscillator back in place
    at every whole second (a chord would see it still) across the straight line is kept at
    d_safe + slack at every instant of the plan (sampled every 0.01 s)."""
    mover = Mover((30.0, 30.0, 30.0), 3.0, OscillateMotion((0.0, 2.0, 1.5), period, 0.4))
    scene = Scene(size=(60.0,) * 3, spheres=(), boxes=(), start=(5.0, 30.0, 30.0),
                  goal=(55.0, 30.0, 30.0), movers=(mover,))
    cfg = SippConfig()
    plan = SippGrid(scene, AStarConfig(), cfg, PhysicsParams()).timed_path(scene.start_array,
                                                                           0.0)
    assert plan is not None
    t = np.arange(0.0, plan.times[-1], 0.01)
    pts = np.stack([plan.at(x) for x in t])
    assert _mover_gap(scene, t, pts) >= 2.0 + cfg.slack_mm - 1e-9


def test_the_zone_index_changes_no_interval(monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 28: a node's intervals test only the movers its cell lists (sipp with 10,000
    movers ran past 150 s scanning every mover at every node). The index is a cull: with it
    the search makes the same states and the same plan as scanning every mover, here with
    30 slow movers, a fast one (whose boxes span many cells) and one in a corner."""
    from nanonav.planners.closed_loop import sipp

    rng = np.random.default_rng(3)
    movers = [Mover(tuple(rng.uniform(4, 56, 3) * [1.0, 0.5, 0.5]), 1.0,
                    LinearMotion(tuple(rng.normal(0, 0.3, 3)))) for _ in range(30)]
    movers.append(Mover((30.0, 4.0, 26.0), 2.0, LinearMotion((12.0, 0.0, 0.0))))
    movers.append(Mover((2.0, 2.0, 2.0), 1.0, OscillateMotion((1.0, 0.0, 0.0), 30.0)))
    scene = Scene(size=(60.0, 30.0, 30.0), spheres=(), boxes=(), start=(5.0, 15.0, 15.0),
                  goal=(55.0, 15.0, 15.0), movers=tuple(movers))

    def plan(most: int):
        monkeypatch.setattr(sipp, "INDEX_MOST", most)
        grid = SippGrid(scene, AStarConfig(), SippConfig(max_states=1 << 16), PhysicsParams())
        return grid.timed_path(scene.start_array, 3.0), grid.states

    scanned, states = plan(0)  # every zone listed for every cell: the full scan
    assert scanned is not None
    for most in (sipp.INDEX_MOST, 20):  # 20: the fast mover's boxes go to every cell's list
        indexed, states_indexed = plan(most)
        assert states_indexed == states and indexed is not None
        np.testing.assert_array_equal(indexed.times, scanned.times)
        np.testing.assert_array_equal(indexed.points, scanned.points)
    lo, hi = SippGrid(scene, AStarConfig(), SippConfig(), PhysicsParams())._mover_table(3.0)[2:]
    _, items, g, _ = sipp.zone_index(lo, hi, (61, 31, 31), 1.0)
    assert g > 1 and len(items) < len(movers) * lo.shape[1] * g**3 // 8  # zones in few cells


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
