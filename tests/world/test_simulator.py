"""The one simulator: its compiled back end equals the NumPy reference (physics.step and the
NumPy geometry) on random worlds, decision after decision; the noise stream depends on the
physics step alone; the compiled clearance and clamp equal their references."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nanonav.world import geometry, kernels
from nanonav.world.geometry import Obstacles
from nanonav.world.physics import (
    N_ACTIONS,
    PhysicsParams,
    apply_action,
    candidate_velocities,
    clamp_velocity,
)
from nanonav.world.scenes import Box, Scene, Sphere
from nanonav.world.simulator import SceneEntry, Simulator

SEEDS = st.integers(0, 2**31 - 1)


def _random_scene(rng: np.random.Generator, size: float = 20.0) -> Scene:
    spheres = tuple(Sphere(tuple(rng.uniform(0, size, 3)), float(rng.uniform(0.3, 3)))
                    for _ in range(rng.integers(0, 5)))
    boxes = []
    for _ in range(rng.integers(0, 5)):
        lo = rng.uniform(0, size - 1, 3)
        boxes.append(Box(tuple(lo), tuple(lo + rng.uniform(0.05, 5, 3))))
    start = rng.uniform(0.5, size - 0.5, 3)
    return Scene((size,) * 3, spheres, tuple(boxes), tuple(start),
                 tuple(rng.uniform(0.5, size - 0.5, 3)))


def _pair(scenes: list[Scene], physics: PhysicsParams, interval: int, seed: int):
    sims = []
    for backend in ("numba", "numpy"):
        sim = Simulator(len(scenes), physics, interval=interval, backend=backend,
                        max_counts=(5, 5))
        sim.seed([np.random.default_rng([seed, i]) for i in range(len(scenes))])
        sim.start(np.arange(len(scenes)), [SceneEntry.of(s) for s in scenes])
        sims.append(sim)
    return sims


def _decisions(fast: Simulator, ref: Simulator, rng: np.random.Generator, n: int):
    """Fly both simulators through up to ``n`` random decisions of the robots still flying;
    yields each decision's rows and the two :class:`Advance` records."""
    running = np.ones(fast.n, dtype=bool)
    for _ in range(n):
        rows = np.flatnonzero(running)
        if rows.size == 0:
            return
        actions = rng.integers(0, N_ACTIONS, rows.size)
        a = fast.advance(actions, rows, record=True)
        b = ref.advance(actions, rows, record=True)
        np.testing.assert_array_equal(a.event, b.event)
        yield rows, a, b
        running[rows[a.event != 0]] = False


@settings(max_examples=25, deadline=None)
@given(seed=SEEDS, interval=st.integers(1, 5), dv=st.sampled_from([0.2, 0.6]))
def test_compiled_simulator_equals_the_numpy_reference(seed, interval, dv):
    rng = np.random.default_rng(seed)
    scenes = [_random_scene(rng) for _ in range(8)]
    physics = PhysicsParams(disturbance_d=0.05, dv=dv)  # big steps: collisions, walls, goals
    fast, ref = _pair(scenes, physics, interval, seed)
    for rows, a, b in _decisions(fast, ref, rng, 12):
        np.testing.assert_array_equal(a.taken, b.taken)
        np.testing.assert_array_equal(a.infeasible, b.infeasible)
        for k in range(len(rows)):
            np.testing.assert_array_equal(a.trace[k, : a.taken[k]], b.trace[k, : b.taken[k]])
        for name in ("pos", "vel", "steps", "near", "infeasible", "decisions"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)
        np.testing.assert_allclose(fast.energy, ref.energy, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(fast.path_len, ref.path_len, rtol=1e-12)


@settings(max_examples=20, deadline=None)
@given(seed=SEEDS, interval=st.integers(1, 7))
def test_noise_depends_on_the_physics_step_alone(seed, interval):
    """The same actions flown one step per decision and ``interval`` steps per decision give
    the same trajectory: no noise sample is dropped or reordered at a block boundary."""
    scene = Scene((400.0,) * 3, (), (), (200.0,) * 3, (390.0,) * 3)  # nothing to hit
    physics = PhysicsParams(disturbance_d=0.05)
    actions = np.random.default_rng(seed).integers(0, N_ACTIONS, 70)  # > one 256-step block
    paths = []
    for k in (1, interval):
        sim = Simulator(1, physics, interval=k)
        sim.seed([np.random.default_rng(seed)])
        sim.start(np.arange(1), [SceneEntry.of(scene)])
        steps = []
        for a in actions:
            for _ in range(interval // k):
                steps.append(sim.advance(np.array([a]), record=True).trace[0])
        paths.append(np.concatenate(steps))
    np.testing.assert_array_equal(paths[0], paths[1])


@settings(max_examples=40, deadline=None)
@given(seed=SEEDS)
def test_compiled_segment_clearance_equals_geometry(seed):
    rng = np.random.default_rng(seed)
    s, b = rng.integers(0, 6, 2)
    lo = rng.uniform(0, 19, (b, 3))
    obs = Obstacles.build(rng.uniform(0, 20, (s, 3)), rng.uniform(0.3, 4, s), lo,
                          lo + rng.uniform(0.01, 6, (b, 3)))
    size = np.array([20.0, 20.0, 20.0])
    p0, p1 = rng.uniform(-1, 21, (60, 3)), rng.uniform(-1, 21, (60, 3))
    p1[:5] = p0[:5]  # degenerate segments too
    ref = np.minimum(geometry.segment_distance(p0, p1, obs),
                     geometry.segment_wall_clearance(p0, p1, size))
    np.testing.assert_allclose(kernels.segment_clearance(p0, p1, obs, size), ref, atol=1e-9)
    path = rng.uniform(1, 19, (9, 3))
    assert kernels.path_clearance(path, obs, size) == pytest.approx(
        geometry.path_clearance(path, obs, size), abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(seed=SEEDS)
def test_candidate_velocities_are_the_physics_clamp_of_every_action(seed):
    rng = np.random.default_rng(seed)
    params = PhysicsParams(dv=float(rng.uniform(0.05, 0.8)))
    vel = rng.uniform(-1.2, 1.2, (5, 3))
    cand, ok = candidate_velocities(vel, params)
    for i in range(5):
        for a in range(N_ACTIONS):
            v, feasible = apply_action(vel[i:i + 1], np.array([a]), params)
            np.testing.assert_array_equal(cand[i, a], v[0])
            assert ok[i, a] == feasible[0]
    v, feasible = clamp_velocity(np.array([[2.0, 0.0, 0.0], [0.1, 0.0, 0.0]]), 1.0)
    np.testing.assert_allclose(v, [[1.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    assert feasible.tolist() == [False, True]


# ------------------------------------------------------------------ conditions in the simulator


def _conditioned(rng: np.random.Generator, flow_type: str) -> Scene:
    from dataclasses import replace

    from nanonav.world.conditions.flows import ABCFlow, PoiseuilleFlow, TaylorGreenFlow, UniformFlow
    from nanonav.world.conditions.movers import LinearMotion, Mover, OscillateMotion

    base = _random_scene(rng)
    flow = {"uniform": UniformFlow(tuple(rng.uniform(-0.5, 0.5, 3))),
            "pipe": PoiseuilleFlow("x", "pipe", float(rng.uniform(0.2, 0.9))),
            "taylor_green": TaylorGreenFlow(float(rng.uniform(0.2, 0.9)), 15.0),
            "abc": ABCFlow(float(rng.uniform(0.2, 0.9)), 12.0)}[flow_type]
    movers = (Mover((10.0, 10.0, 10.0), 2.0, LinearMotion(tuple(rng.uniform(-3, 3, 3)))),
              Mover((6.0, 12.0, 8.0), 1.5, OscillateMotion((0.0, 4.0, 0.0), 9.0, 0.3)))
    return replace(base, flow=flow, movers=movers)


@settings(max_examples=20, deadline=None)
@given(seed=SEEDS, flow_type=st.sampled_from(["uniform", "pipe", "taylor_green", "abc"]),
       interval=st.integers(1, 4))
def test_compiled_simulator_equals_the_reference_with_flow_and_movers(seed, flow_type,
                                                                      interval):
    """Flow fields and movers live in the one simulator: the kernels and the NumPy reference
    (physics.step with the flow field and the exact mover contact test) agree."""
    rng = np.random.default_rng(seed)
    scenes = [_conditioned(rng, flow_type) for _ in range(6)]
    fast, ref = _pair(scenes, PhysicsParams(disturbance_d=0.01, dv=0.6), interval, seed)
    flown = 0
    for rows, _, _ in _decisions(fast, ref, rng, 15):
        np.testing.assert_allclose(fast.pos, ref.pos, rtol=0, atol=1e-9)
        flown += len(rows)
    assert flown > 0


def test_a_robot_without_command_drifts_exactly_u_dt_per_step_in_uniform_flow():
    from dataclasses import replace

    from nanonav.world.conditions.flows import UniformFlow

    u = (0.3, -0.2, 0.1)
    scene = replace(Scene((100.0,) * 3, (), (), (50.0,) * 3, (90.0,) * 3), flow=UniformFlow(u))
    sim = Simulator(1, PhysicsParams(brownian=False), interval=5)
    sim.seed([np.random.default_rng(0)])
    sim.start(np.arange(1), [SceneEntry.of(scene)])
    trace = sim.advance(np.array([13]), record=True).trace[0]  # action 13 keeps v = 0
    np.testing.assert_allclose(np.diff(np.vstack([[50.0] * 3, trace]), axis=0),
                               np.tile(u, (5, 1)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.flow_at(np.arange(1)), [u])


def test_a_mover_that_sweeps_through_a_resting_robot_ends_its_episode_in_collision():
    from dataclasses import replace

    from nanonav.world.conditions.movers import LinearMotion, Mover
    from nanonav.world.physics import Event

    # A 1 mm sphere at 40 mm/s crosses the robot's position within one step (no tunnelling).
    mover = Mover((5.0, 50.0, 50.0), 1.0, LinearMotion((40.0, 0.0, 0.0)))
    scene = replace(Scene((100.0,) * 3, (), (), (50.0,) * 3, (90.0,) * 3), movers=(mover,))
    sim = Simulator(1, PhysicsParams(brownian=False))
    sim.seed([np.random.default_rng(0)])
    sim.start(np.arange(1), [SceneEntry.of(scene)])
    assert sim.advance(np.array([13])).event[0] == Event.NONE  # 5 -> 45 mm: it has not come
    assert sim.advance(np.array([13])).event[0] == Event.COLLISION  # 45 -> 85: it swept by


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_mover_at_1e15_mm_per_s_is_a_blur_that_ends_the_flight_at_once(backend):
    """Issue 28: a 1e15 mm/s mover hung the simulator (every wall reflection walked). Its axes
    cross their span ~1e13 times a step, so it is taken as filling its box: a collision on
    the first step (a Python-built scene; no file may hold it)."""
    from dataclasses import replace

    from nanonav.world.conditions.movers import LinearMotion, Mover
    from nanonav.world.physics import Event

    mover = Mover((20.0, 20.0, 80.0), 3.0, LinearMotion((1e15, -7e14, 3e14)))
    scene = replace(Scene((100.0,) * 3, (), (), (50.0,) * 3, (90.0,) * 3), movers=(mover,))
    sim = Simulator(1, PhysicsParams(brownian=False), interval=4, backend=backend)
    sim.seed([np.random.default_rng(0)])
    sim.start(np.arange(1), [SceneEntry.of(scene)])
    adv = sim.advance(np.array([13]))
    assert adv.event[0] == Event.COLLISION and adv.taken[0] == 1


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_an_oscillator_back_in_place_each_whole_second_still_hits_a_resting_robot(backend):
    """Issue 28: a 1 s oscillator is at the same place at every whole second, so the chord of
    each 1 s step stands still; its swing through the robot between them is a collision."""
    from dataclasses import replace

    from nanonav.world.conditions.movers import Mover, OscillateMotion
    from nanonav.world.physics import Event

    # Centre 65 mm, swing 15 mm along x, phase 0: at whole seconds at 65 mm (10 mm beyond the
    # 5 mm reach of the robot at 50 mm), at t = 0.75 s at 50 mm, right through it.
    mover = Mover((65.0, 50.0, 50.0), 5.0, OscillateMotion((15.0, 0.0, 0.0), 1.0))
    scene = replace(Scene((100.0,) * 3, (), (), (50.0,) * 3, (90.0,) * 3), movers=(mover,))
    sim = Simulator(1, PhysicsParams(brownian=False), backend=backend)
    sim.seed([np.random.default_rng(0)])
    sim.start(np.arange(1), [SceneEntry.of(scene)])
    assert sim.advance(np.array([13])).event[0] == Event.COLLISION


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("case", ["noise", "flow"])
def test_a_state_beyond_float_range_ends_the_episode_with_its_own_reason(backend, case):
    """Issue 28: a step whose position leaves float range (here an infinite noise, or a
    Taylor-Green wavelength of 1e-310, whose k is infinite: no scene file may hold either)
    ends the episode as NON_FINITE ('non_finite') where the robot was, instead of flying NaN
    to the step limit; the compiled kernel and the NumPy reference alike."""
    from dataclasses import replace

    from nanonav.world.conditions.flows import TaylorGreenFlow
    from nanonav.world.physics import Event

    scene = Scene((100.0,) * 3, (), (), (50.0,) * 3, (90.0,) * 3)
    physics = PhysicsParams()
    if case == "noise":
        physics = PhysicsParams(disturbance_d=1e308)  # a noise std of sqrt(2e308) = inf
    else:
        scene = replace(scene, flow=TaylorGreenFlow(0.5, 1e-310))
    sim = Simulator(1, physics, interval=5, backend=backend)
    sim.seed([np.random.default_rng(0)])
    sim.start(np.arange(1), [SceneEntry.of(scene)])
    with np.errstate(all="ignore"):
        adv = sim.advance(np.array([26]), record=True)
    assert adv.event[0] == Event.NON_FINITE and Event.NON_FINITE.reason == "non_finite"
    assert adv.taken[0] == 1 and sim.steps[0] == 1
    np.testing.assert_array_equal(sim.pos[0], scene.start)  # where the step began
    np.testing.assert_array_equal(adv.trace[0, 0], scene.start)
    assert sim.path_len[0] == 0.0 and np.isfinite(sim.energy[0]) and sim.energy[0] < 1.0


def test_a_flight_that_leaves_float_range_reports_it_finite():
    """The whole way up: the flight ends 'non_finite' with a finite trajectory, so plan's JSON
    can say so."""
    from dataclasses import replace

    from nanonav.planners import make_planner, solve
    from nanonav.world.conditions.flows import TaylorGreenFlow
    from nanonav.world.sensing import Sensing

    scene = replace(Scene((100.0,) * 3, (), (), (50.0,) * 3, (90.0,) * 3),
                    flow=TaylorGreenFlow(0.5, 1e-310))
    with np.errstate(all="ignore"):
        out = solve(make_planner("astar"), scene, seed=0, sensing=Sensing("map"))
    ex = out.execution
    assert ex.reason == "non_finite" and not ex.success and ex.steps == 1
    assert np.all(np.isfinite(ex.trajectory)) and np.isfinite(ex.path_length_mm)


def test_scene_limits_set_the_step_and_energy_budget_of_its_robots():
    from dataclasses import replace

    from nanonav.world.conditions.limits import Limits

    scene = Scene((100.0,) * 3, (), (), (50.0,) * 3, (90.0,) * 3)
    long = replace(scene, limits=Limits(10, 10))
    sim = Simulator(2, PhysicsParams())
    sim.start(np.arange(2), [SceneEntry.of(scene), SceneEntry.of(long)])
    p = PhysicsParams()
    assert sim.limit.tolist() == [p.step_limit(100.0),
                                  PhysicsParams(step_limit_lengths=10).step_limit(100.0)]
    assert sim.e0[1] == pytest.approx(10 / 3 * sim.e0[0])
