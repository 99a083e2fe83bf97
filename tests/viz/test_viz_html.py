"""Interactive HTML views: decimation, the traces and frames of a view, flow arrows, movers,
file writing and the size of large views (the browser tests are in test_browser.py)."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.viz.html import (
    DIV_ID,
    Flight,
    MoverTrack,
    ViewConfig,
    build_view,
    decimate,
    frame_times,
    write_view,
)
from nanonav.world.conditions.flows import cell_centres
from nanonav.world.geometry import clearance
from nanonav.world.scenes import Box, Scene, Sphere

SCENE = Scene(size=(40.0, 40.0, 40.0), spheres=(Sphere((20.0, 20.0, 20.0), 5.0),),
              boxes=(Box((2.0, 28.0, 2.0), (10.0, 36.0, 12.0)),), start=(3.0, 3.0, 3.0),
              goal=(37.0, 37.0, 37.0))


def _line(a, b, n):
    return np.linspace(a, b, n)


def _walk(rng: np.random.Generator, n: int, size: float = 40.0) -> np.ndarray:
    steps = rng.normal(0.0, 0.4, (n, 3))
    return np.clip(np.cumsum(steps, axis=0) + size / 2, 0.5, size - 0.5)


def _by_role(view, role):
    return view.trace(role)


# ------------------------------------------------------------------ decimation


def test_decimate_keeps_everything_within_budget():
    p = _line([0, 0, 0], [10, 0, 0], 50)
    assert np.array_equal(decimate(p, 50), np.arange(50))


def test_decimate_bounds_points_keeps_ends_and_the_corner():
    leg1 = _line([0, 0, 0], [30, 0, 0], 3001)
    leg2 = _line([30, 0, 0], [30, 30, 0], 3001)[1:]
    p = np.concatenate([leg1, leg2])  # one right-angle corner at index 3000
    idx = decimate(p, 100, turn_deg=15.0)
    assert len(idx) <= 100
    assert idx[0] == 0 and idx[-1] == len(p) - 1
    assert 3000 in idx
    assert np.all(np.diff(idx) > 0)
    # The thinned polyline stays on the original: every dropped point lies on a kept segment.
    kept = p[idx]
    assert np.abs(np.diff(kept[:, :2], axis=0)).min(axis=1).max() < 1e-9


def test_decimate_keeps_the_sharpest_turns_when_there_are_too_many():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(5000, 3))  # every point a turn
    p[2500] = [100.0, 100.0, 100.0]  # the sharpest spike of all
    idx = decimate(p, 200)
    assert len(idx) <= 200 and 2500 in idx


def test_decimate_a_pause_is_not_a_turn():
    p = np.concatenate([_line([0, 0, 0], [10, 0, 0], 500), np.repeat([[10, 0, 0]], 500, 0),
                        _line([10, 0, 0], [20, 0, 0], 500)])
    idx = decimate(p, 40)
    assert len(idx) <= 40


@pytest.mark.parametrize("budget", [1, 2, 3, 4, 5])
def test_decimate_any_small_budget_keeps_the_ends_and_the_sharpest_turns(budget):
    rng = np.random.default_rng(budget)
    p = rng.normal(size=(1000, 3))  # every point a turn
    p[600] = [50.0, 50.0, 50.0]  # the sharpest spike of all
    idx = decimate(p, budget)
    assert 1 <= len(idx) <= budget
    assert np.all(np.diff(idx) > 0) and idx.dtype == np.int64
    assert idx[0] == 0
    if budget >= 2:
        assert idx[-1] == len(p) - 1
    if budget >= 3:
        assert 600 in idx


@pytest.mark.parametrize("budget", [1, 2, 3, 7, 800])
def test_decimate_bounds_large_inputs(budget):
    rng = np.random.default_rng(1)
    for p in (rng.normal(size=(200_000, 3)), _line([0, 0, 0], [1, 1, 1], 200_000)):
        idx = decimate(p, budget)
        assert len(idx) <= budget
        assert idx[0] == 0 and (budget == 1 or idx[-1] == len(p) - 1)
    assert len(decimate(p, budget)) == budget  # a straight line fills its budget evenly


def test_decimate_rejects_a_budget_below_one():
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="budget"):
            decimate(np.zeros((10, 3)), bad)


# ------------------------------------------------------------------ the figure


def _flights():
    a = Flight("astar", _line([3, 3, 3], [37, 37, 37], 61), plan=[[3, 3, 3], [37, 37, 37]],
               outcome="goal")
    swarm = [Flight("swarm", _line([3, 3 + 5 * i, 3], [37, 3 + 5 * i, 30], 31 + 10 * i),
                    robot=i, outcome="goal" if i else "collision") for i in range(3)]
    return [a, *swarm]


def test_one_flown_trace_and_one_marker_trace_per_navigator():
    fig = build_view(SCENE, _flights())
    flown = _by_role(fig, "flown")
    assert [t.meta["navigator"] for t in flown] == ["astar", "swarm"]
    assert flown[0].name == "astar (goal)" and flown[1].name == "swarm (2/3 at goal)"
    assert [t.meta["navigator"] for t in _by_role(fig, "robot")] == ["astar", "swarm"]
    # The swarm's three robots share one trace, split by gaps (NaN rows).
    x = np.asarray(flown[1].x, dtype=float)
    assert np.isnan(x).sum() == 2 and np.isfinite(x).sum() == 31 + 41 + 51
    assert len(_by_role(fig, "obstacles")) == 2
    assert {t.name for t in fig.figure.data} >= {"start", "goal"}


def test_plan_is_drawn_on_demand_only():
    fig = build_view(SCENE, _flights())
    plans = _by_role(fig, "plan")
    assert [t.meta["navigator"] for t in plans] == ["astar"]  # the swarm has no plan
    assert plans[0].visible == "legendonly"


def test_hover_data_time_speed_and_clearance():
    traj = np.array([[3.0, 3.0, 3.0], [4.0, 3.0, 3.0], [4.0, 5.0, 3.0]])
    fig = build_view(SCENE, [Flight("a", traj, dt=2.0)])
    cd = np.asarray(_by_role(fig, "flown")[0].customdata, dtype=float)
    assert np.allclose(cd[:, 1], [0.0, 2.0, 4.0])  # time, s
    assert np.allclose(cd[:, 2], [0.0, 0.5, 1.0])  # ground speed, mm/s
    expect = clearance(traj, SCENE.obstacles(), SCENE.size_array)
    assert np.allclose(cd[:, 3], expect, atol=1e-4)
    assert np.allclose(cd[:, 3], [3.0, 3.0, 3.0])  # nearest wall, 3 mm away


def test_frames_move_the_markers_and_hold_the_end():
    flights = _flights()
    fig = build_view(SCENE, flights)
    assert len(fig.frames) == 61  # one per physics step of the longest flight (60 s)
    robot_idx = [i for i, t in enumerate(fig.figure.data) if t.meta.get("role") == "robot"]
    for k in (0, 30, 60):
        fr = fig.frames[k]
        assert fr["traces"] == robot_idx and fr["name"] == str(k)
        astar, swarm = fr["data"]
        assert np.allclose([astar["x"][0], astar["y"][0], astar["z"][0]],
                           flights[0].trajectory[k], atol=1e-4)
        # Robot 0 of the swarm ended at step 30: it stays at its last point.
        assert np.allclose([swarm["x"][0], swarm["y"][0], swarm["z"][0]],
                           flights[1].trajectory[min(k, 30)], atol=1e-4)
        assert swarm["customdata"][0, 1] == min(k, 30)  # the time shown is the robot's own
        assert (swarm["customdata"][0, 2] == 0.0) == (k == 0 or k > 30)  # at rest at the ends
    slider = fig.figure.layout.sliders[0]
    assert len(slider.steps) == 61 and list(slider.steps[-1].args[0]) == ["60"]
    assert [b.label for b in fig.figure.layout.updatemenus[0].buttons] == ["play", "pause"]


def test_frames_are_bounded():
    fig = build_view(SCENE, [Flight("a", _line([3, 3, 3], [37, 37, 37], 1001))],
                     config=ViewConfig(max_frames=50))
    assert len(fig.frames) == 50
    assert np.allclose(frame_times([Flight("a", np.zeros((11, 3)), dt=0.5)], [], 100),
                       np.arange(11) * 0.5)


def test_scene_alone_has_no_animation():
    fig = build_view(SCENE)
    assert not fig.frames and not fig.figure.layout.sliders
    assert not _by_role(fig, "flown")


def test_flow_arrows_from_a_flow_callable():
    def shear(p):  # u = (0.01 z, 0, 0) mm/s
        return np.column_stack([0.01 * p[:, 2], np.zeros(len(p)), np.zeros(len(p))])

    fig = build_view(SCENE, flow=shear, config=ViewConfig(flow_grid=4))
    (cone,) = _by_role(fig, "flow")
    grid = cell_centres(SCENE.size, 4)
    free = grid[clearance(grid, SCENE.obstacles(), SCENE.size_array) > 0]
    assert len(cone.x) == len(free) < 64  # arrows inside the sphere are dropped
    assert np.allclose(np.asarray(cone.u, dtype=float), 0.01 * np.asarray(cone.z, dtype=float),
                       atol=1e-6)
    assert np.allclose(cone.v, 0.0)


def test_flow_that_returns_the_wrong_shape_is_rejected():
    with pytest.raises(ValueError, match=r"^flow: must map"):
        build_view(SCENE, flow=lambda p: np.zeros(3))


def test_still_flow_draws_no_arrows():
    fig = build_view(SCENE, flow=lambda p: np.zeros_like(p))
    assert not _by_role(fig, "flow")


def test_movers_move_with_the_frames_and_count_in_clearance():
    t = np.arange(21.0)
    centers = np.column_stack([10 + t, np.full(21, 10.0), np.full(21, 30.0)])
    mover = MoverTrack(centers, radius=2.0)
    robot = Flight("a", np.repeat([[10.0, 10.0, 26.0]], 21, axis=0))
    fig = build_view(SCENE, [robot], movers=[mover])
    mesh_idx = next(i for i, t_ in enumerate(fig.figure.data) if t_.meta.get("role") == "mover")
    assert mesh_idx == fig.frames[0]["traces"][-1]
    for k in (0, 10, 20):
        mesh = fig.frames[k]["data"][-1]
        verts = np.column_stack([mesh["x"], mesh["y"], mesh["z"]]).astype(float)
        assert np.allclose(verts.mean(axis=0)[[1, 2]], centers[k, 1:], atol=0.3)
        assert abs(verts[:, 0].min() - (centers[k, 0] - 2.0)) < 1e-4
    # At t = 0 the mover's surface is 2 mm above the robot (closer than any wall or obstacle).
    cd = np.asarray(_by_role(fig, "robot")[0].customdata, dtype=float)
    assert cd[0, 3] == pytest.approx(2.0, abs=1e-4)
    assert _by_role(fig, "mover_path")[0].visible == "legendonly"


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"trajectory": np.zeros((4, 2))}, "flight 'a': trajectory: must be an"),
    ({"trajectory": np.zeros((0, 3))}, "flight 'a': trajectory: must be an"),
    ({"trajectory": [[0, 0, np.nan]]}, "trajectory: must hold finite"),
    ({"trajectory": np.zeros((2, 3)), "dt": 0.0}, "flight 'a': dt: must be"),
])
def test_bad_flights_are_rejected_naming_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Flight("a", **kwargs)


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match=r"ViewConfig\.max_frames"):
        ViewConfig(max_frames=1)
    with pytest.raises(ValueError, match="mover 'm': radius"):
        MoverTrack(np.zeros((2, 3)), radius=-1.0, name="m")


# ------------------------------------------------------------------ files


def test_write_view_is_self_contained_and_atomic(tmp_path):
    out = write_view(build_view(SCENE, _flights()), tmp_path / "sub" / "view.html")
    text = out.read_text()
    assert f'id="{DIV_ID}"' in text
    assert "<script src=" not in text  # plotly.js is embedded, nothing to fetch
    assert "Plotly.newPlot" in text and len(text) > 3_000_000
    assert [p.name for p in out.parent.iterdir()] == ["view.html"]


def test_a_128_robot_flight_stays_under_20_mb(tmp_path):
    rng = np.random.default_rng(3)
    flights = [Flight("swarm", _walk(rng, 1601), robot=i, outcome="goal") for i in range(128)]
    flights += [Flight("astar", _walk(rng, 1601))]
    cfg = ViewConfig()
    fig = build_view(SCENE, flights, config=cfg)
    swarm = _by_role(fig, "flown")[1]
    drawn = np.isfinite(np.asarray(swarm.x, dtype=float)).sum()
    assert drawn <= cfg.max_points_per_trace
    assert len(fig.frames) == cfg.max_frames
    size = write_view(fig, tmp_path / "swarm.html").stat().st_size
    assert size < 20e6, f"{size / 1e6:.1f} MB"


def test_frames_serialise_as_typed_arrays_that_decode_to_the_positions():
    import base64

    flights = _flights()
    spec = build_view(SCENE, flights).to_dict()
    fr = spec["frames"][45]["data"][0]
    assert fr["x"]["dtype"] == "f4" and fr["customdata"]["shape"] == "1, 4"
    x = np.frombuffer(base64.b64decode(fr["x"]["bdata"]), dtype="<f4")
    assert np.allclose(x, flights[0].trajectory[45, 0], atol=1e-4)


def test_hover_reads_out_position_time_speed_and_clearance():
    fig = build_view(SCENE, _flights())
    for trace in (*_by_role(fig, "flown"), *_by_role(fig, "robot")):
        tpl = trace.hovertemplate
        for part in ("%{x:", "%{y:", "%{z:", "t = %{customdata[1]", "speed %{customdata[2]",
                     "clearance %{customdata[3]", "robot %{customdata[0]}"):
            assert part in tpl, (trace.name, part)
    assert all(t.hoverinfo == "skip" for t in _by_role(fig, "obstacles"))


# ------------------------------------------------------------------ large inputs stay bounded


def test_a_swarm_larger_than_the_page_is_sampled_and_said():
    # 6000 robots share the default 20,000-point trace: 3 points each made decimate divide
    # by zero; now 1000 of them are drawn, evenly sampled, and the view says so.
    rng = np.random.default_rng(5)
    flights = [Flight("swarm", _walk(rng, 12), robot=i, outcome="goal" if i % 3 else "timeout")
               for i in range(6000)]
    cfg = ViewConfig()
    view = build_view(SCENE, flights, config=cfg)
    (flown,) = _by_role(view, "flown")
    assert flown.meta["robots"] == 6000 and flown.meta["drawn"] == cfg.max_robots
    assert flown.name == "swarm (4000/6000 at goal, 1000 drawn)"
    assert np.isfinite(np.asarray(flown.x, dtype=float)).sum() <= cfg.max_points_per_trace
    drawn = set(np.asarray(flown.customdata, dtype=float)[:, 0][np.isfinite(
        np.asarray(flown.x, dtype=float))].astype(int))
    assert len(drawn) == 1000 and 0 in drawn and 5999 in drawn
    assert all(len(f["data"][0]["x"]) == 1000 for f in view.frames)
    assert view.notes == ("swarm: drawing 1000 of its 6000 robots, evenly sampled (a page "
                          "draws at most 1000 per navigator); the legend counts them all",)


def test_robots_drawn_are_capped_by_the_trace_budget_too():
    flights = [Flight("s", _line([3, 3, 3], [37, 37, 37], 50), robot=i) for i in range(80)]
    view = build_view(SCENE, flights, config=ViewConfig(max_points_per_trace=60))
    (flown,) = _by_role(view, "flown")
    assert flown.meta["drawn"] == 30  # two points (its ends) for every drawn robot
    assert np.isfinite(np.asarray(flown.x, dtype=float)).sum() <= 60


def _crowded(n_spheres: int, n_boxes: int) -> Scene:
    rng = np.random.default_rng(n_spheres)
    spheres = tuple(Sphere(tuple(c), float(r)) for c, r in
                    zip(rng.uniform(8, 92, (n_spheres, 3)), rng.uniform(0.2, 0.6, n_spheres),
                        strict=True))
    boxes = tuple(Box(tuple(c), tuple(c + s)) for c, s in
                  zip(rng.uniform(8, 90, (n_boxes, 3)), rng.uniform(0.3, 1.2, n_boxes),
                      strict=True))
    return Scene(size=(100.0, 100.0, 100.0), spheres=spheres, boxes=boxes,
                 start=(2.0, 2.0, 2.0), goal=(98.0, 98.0, 98.0))


def _mesh_vertices(view) -> int:
    return sum(len(t.x) for t in _by_role(view, "obstacles"))


def test_many_obstacles_give_a_bounded_page(tmp_path):
    cfg = ViewConfig(max_obstacle_vertices=20_000)
    flight = [Flight("a", _line([2, 2, 2], [98, 98, 98], 400))]
    sizes = []
    for n in (3000, 6000):
        scene = _crowded(n, n // 3)
        view = build_view(scene, flight, config=cfg)
        assert _mesh_vertices(view) <= cfg.max_obstacle_vertices
        spheres, boxes = _by_role(view, "obstacles")
        shown = int(spheres.name.split(" ")[1][1:]) + int(boxes.name.split(" ")[1][1:])
        assert spheres.name.endswith(f"of {n}, largest)")
        assert boxes.name.endswith(f"of {n // 3}, largest)")
        assert view.notes == (f"drawing the {shown} largest of the scene's {n + n // 3} "
                              "obstacles (the page holds at most 20000 obstacle mesh "
                              "vertices); the flights and the hover's clearance count them all",)
        sizes.append(write_view(view, tmp_path / f"{n}.html").stat().st_size)
    assert abs(sizes[1] - sizes[0]) < 0.1 * 1e6  # twice the obstacles, the same page


def test_obstacles_are_drawn_coarser_before_any_is_left_out():
    scene = _crowded(400, 100)
    view = build_view(scene, config=ViewConfig(max_obstacle_vertices=20_000))
    spheres, boxes = _by_role(view, "obstacles")
    assert spheres.name == "spheres (400)" and boxes.name == "boxes (100)"
    assert _mesh_vertices(view) <= 20_000 and not view.notes
    assert len(spheres.x) == 400 * 45  # 9 segments round (9 x 5 vertices), not the default 16


def test_many_movers_are_drawn_coarser_within_the_vertex_budget():
    rng = np.random.default_rng(2)
    movers = [MoverTrack(_walk(rng, 201), 1.0, name=f"m{i}") for i in range(100)]
    cfg = ViewConfig(max_mover_vertices=500_000)
    view = build_view(SCENE, movers=movers, config=cfg)
    (mesh,) = _by_role(view, "mover")
    per_frame = len(view.frames[0]["data"][0]["x"])
    assert per_frame == len(mesh.x) and per_frame * len(view.frames) <= 500_000
    assert per_frame >= 100 * 12  # every mover drawn
