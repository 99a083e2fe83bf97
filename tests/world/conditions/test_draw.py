"""Conditions added to generated scenes: same obstacles, same seed rules, valid /2 scenes."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.world import ScenarioSpec, generate
from nanonav.world.conditions.draw import ConditionsSpec, apply_conditions, generate_with
from nanonav.world.conditions.flows import ABCFlow, PoiseuilleFlow, TaylorGreenFlow, UniformFlow
from nanonav.world.conditions.limits import Limits
from nanonav.world.conditions.movers import LinearMotion, OscillateMotion
from nanonav.world.families import MAZE_LIMITS
from nanonav.world.generators import GenerationError, is_feasible
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import D_SAFE, FORMAT, FORMAT_V2, Scene, scene_physics, to_dict

VMAX = PhysicsParams().v_max
FULL = ConditionsSpec(flow="abc", flow_speed=0.6, wavelength=50.0, movers=6, mover_speed=0.3,
                      gates=3, disturbance_pe=20.0, robots=8)


def same_obstacles(a: Scene, b: Scene) -> bool:
    return (a.size, a.spheres, a.boxes, a.start, a.goal) == (b.size, b.spheres, b.boxes,
                                                             b.start, b.goal)


@pytest.mark.parametrize("kind", ["mixed", "maze", "porous"])
def test_conditions_leave_the_obstacles_and_endpoints_unchanged(kind: str) -> None:
    spec = ScenarioSpec(kind=kind, seed=4)
    plain = generate(spec)
    for cond in (FULL, ConditionsSpec(flow="uniform", flow_speed=0.5), ConditionsSpec(gates=2)):
        scene = generate_with(spec, cond)
        assert same_obstacles(scene, plain)
        assert Scene.from_json(scene.to_json()) == scene  # a valid /2 scene, exact round trip
        assert to_dict(scene)["format"] == FORMAT_V2
    assert generate_with(spec, ConditionsSpec()) == plain
    assert to_dict(plain)["format"] == (FORMAT_V2 if kind == "maze" else FORMAT)


def test_same_seed_same_scene_and_seeds_differ() -> None:
    spec = ScenarioSpec(seed=9)
    a, b = generate_with(spec, FULL), generate_with(spec, FULL)
    assert a == b and a.to_json() == b.to_json()
    c = generate_with(spec.with_seed(10), FULL)
    assert c.movers != a.movers
    # Adding a condition does not reshuffle the flow drawn before it.
    assert generate_with(spec, ConditionsSpec(flow="uniform", flow_speed=0.5)).flow == \
        generate_with(spec, ConditionsSpec(flow="uniform", flow_speed=0.5, gates=1)).flow


def test_the_full_example_has_every_condition() -> None:
    spec = ScenarioSpec(seed=3)
    scene = generate_with(spec, FULL)
    assert scene.flow == ABCFlow(round(0.6 * VMAX, 9), 50.0)
    assert scene.noise.disturbance_D == pytest.approx(VMAX / 20.0)
    linear = [m for m in scene.movers if isinstance(m.motion, LinearMotion)]
    gates = [m for m in scene.movers if isinstance(m.motion, OscillateMotion)]
    assert len(linear) == 6 and len(gates) == 3
    for m in linear:
        assert np.linalg.norm(m.motion.velocity) == pytest.approx(0.3 * VMAX, rel=1e-6)
        assert m.radius == 4.0
    assert len(scene.robots) == 8 and scene.robot_radius == 0.5
    assert (scene.robots[0].start, scene.robots[0].goal) == (scene.start, scene.goal)
    for r in scene.robots[1:]:
        assert is_feasible(Scene(scene.size, scene.spheres, scene.boxes, r.start, r.goal),
                           spec.d_safe, spec.check_resolution)
    starts = np.array([r.start for r in scene.robots])
    gaps = np.linalg.norm(starts[:, None] - starts[None], axis=-1) + np.eye(8) * 1e9
    assert gaps.min() >= 2 * 0.5 + D_SAFE
    assert scene.meta["conditions"] == FULL.changed() and scene.meta["seed"] == 3


def test_gates_swing_across_the_line_and_cross_it() -> None:
    scene = generate_with(ScenarioSpec(seed=1), ConditionsSpec(gates=3, gate_amplitude=12.0))
    s, g = scene.start_array, scene.goal_array
    line = (g - s) / np.linalg.norm(g - s)
    for i, m in enumerate(scene.movers):
        np.testing.assert_allclose(m.center, s + (i + 1) / 4 * (g - s), atol=1e-5)
        amp = np.array(m.motion.amplitude)
        assert np.linalg.norm(amp) == pytest.approx(12.0, rel=1e-6)
        assert abs(np.dot(amp, line)) < 1e-4
        assert m.motion.period == 40.0


def test_flows_are_across_the_line() -> None:
    spec = ScenarioSpec(seed=2)
    scene = generate_with(spec, ConditionsSpec(flow="uniform", flow_speed=0.5))
    line = scene.goal_array - scene.start_array
    assert isinstance(scene.flow, UniformFlow)
    u = np.array(scene.flow.velocity)
    assert np.linalg.norm(u) == pytest.approx(0.5 * VMAX, rel=1e-6)
    assert abs(np.dot(u, line)) / np.linalg.norm(line) < 1e-6
    pipe = generate_with(spec, ConditionsSpec(flow="poiseuille", flow_speed=0.8)).flow
    assert isinstance(pipe, PoiseuilleFlow) and pipe.profile == "pipe"
    assert pipe.axis == "xyz"[int(np.argmin(np.abs(line)))]
    slit = generate_with(spec, ConditionsSpec(flow="poiseuille", flow_speed=0.8,
                                              flow_profile="slit")).flow
    assert slit.normal == "xyz"[int(np.argmax(np.abs(line)))]  # type: ignore[union-attr]
    tg = generate_with(spec, ConditionsSpec(flow="taylor_green", flow_speed=0.8,
                                            wavelength=40.0)).flow
    assert tg == TaylorGreenFlow(round(0.8 * VMAX, 9), 40.0)


def test_maze_scenes_carry_their_budget() -> None:
    scene = generate(ScenarioSpec(kind="maze", seed=0))
    assert scene.limits == MAZE_LIMITS == Limits(10.0, 10.0)
    p = scene_physics(scene)
    assert p.step_limit(100.0) == PhysicsParams(step_limit_lengths=10.0).step_limit(100.0)
    assert generate(ScenarioSpec(kind="mixed", seed=0)).limits == Limits()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"flow": "vortex"}, "flow"), ({"flow_speed": -0.1}, "flow_speed"),
     ({"flow_profile": "duct"}, "flow_profile"), ({"wavelength": 0.0}, "wavelength"),
     ({"movers": -1}, "movers"), ({"movers": 1.5}, "movers"), ({"gates": True}, "gates"),
     ({"mover_speed": float("nan")}, "mover_speed"), ({"robots": 0}, "robots"),
     ({"disturbance_pe": 0.0}, "disturbance_pe"), ({"gate_period": -1.0}, "gate_period"),
     ({"robot_radius": -1.0}, "robot_radius"), ({"gate_amplitude": -1.0}, "gate_amplitude"),
     # the scene format's caps, shared (issue 28)
     ({"flow_speed": 100.5}, "flow_speed"), ({"mover_speed": 1e15}, "mover_speed"),
     ({"disturbance_pe": 1e-300}, "disturbance_pe"), ({"gate_period": 1e-310}, "gate_period"),
     ({"robot_radius": 1e308}, "robot_radius"), ({"movers": 1001}, "movers"),
     ({"robots": 10_000}, "robots"), ({"movers": 600, "gates": 600}, "gates")],
)
def test_spec_errors_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=f"^{field}:"):
        ConditionsSpec(**kwargs)


def test_conditions_a_scene_file_would_refuse_are_refused_by_their_option() -> None:
    """What the generator writes, the reader reads: a wavelength below the floor, a gate
    faster than the speed cap or swinging wider than the workspace name their field."""
    spec = ScenarioSpec(size=50.0, seed=0)
    scene = generate(spec)
    with pytest.raises(GenerationError, match=r"^wavelength: must be at least 0.05 mm"):
        apply_conditions(scene, ConditionsSpec(flow="abc", flow_speed=0.5, wavelength=1e-310),
                         spec)
    with pytest.raises(GenerationError, match=r"^gate_period:"):
        apply_conditions(scene, ConditionsSpec(gates=1, gate_period=0.5), spec)
    with pytest.raises(GenerationError, match=r"^gate_amplitude:"):
        apply_conditions(scene, ConditionsSpec(gates=1, gate_amplitude=900.0, gate_period=1e3),
                         spec)
    # At the caps themselves the scene is written and read back.
    fast = apply_conditions(scene, ConditionsSpec(flow="uniform", flow_speed=100.0, movers=2,
                                                  mover_speed=100.0, disturbance_pe=0.01),
                            spec)
    assert Scene.from_json(fast.to_json()) == fast


def test_impossible_placements_raise_a_generation_error() -> None:
    spec = ScenarioSpec(size=50.0, seed=0)
    scene = generate(spec)
    with pytest.raises(GenerationError, match=r"^mover_radius:"):
        apply_conditions(scene, ConditionsSpec(movers=1, mover_radius=30.0), spec)
    with pytest.raises(GenerationError, match=r"^movers:"):
        apply_conditions(scene, ConditionsSpec(movers=1, mover_radius=24.0), spec)


def test_more_gates_than_fit_on_the_line_raise_naming_gates() -> None:
    # Gates sit at 1/(n+1) ... n/(n+1) of the start-goal line; with 50 the first one's centre
    # was within d_safe of the start, and the scene's validator refused 'movers[0].center'.
    spec = ScenarioSpec(size=100.0, seed=0)
    scene = generate(spec)
    reach = ConditionsSpec().gate_radius + scene.robot_radius + D_SAFE
    most = int(scene.straight_distance / reach) - 1
    fits = apply_conditions(scene, ConditionsSpec(gates=most), spec)
    assert sum(m.motion.type == "oscillate" for m in fits.movers) == most
    for n in (most + 1, 50, 1000):
        with pytest.raises(GenerationError, match=rf"^gates: gate 0 of {n}, .* at most {most} "
                           "gates of radius 5 mm fit"):
            apply_conditions(scene, ConditionsSpec(gates=n), spec)
