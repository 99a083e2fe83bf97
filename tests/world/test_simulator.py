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


@settings(max_examples=25, deadline=None)
@given(seed=SEEDS, interval=st.integers(1, 5), dv=st.sampled_from([0.2, 0.6]))
def test_compiled_simulator_equals_the_numpy_reference(seed, interval, dv):
    rng = np.random.default_rng(seed)
    scenes = [_random_scene(rng) for _ in range(8)]
    physics = PhysicsParams(disturbance_d=0.05, dv=dv)  # big steps: collisions, walls, goals
    fast, ref = _pair(scenes, physics, interval, seed)
    running = np.ones(len(scenes), dtype=bool)
    for _ in range(12):
        rows = np.flatnonzero(running)
        if rows.size == 0:
            break
        actions = rng.integers(0, N_ACTIONS, rows.size)
        a = fast.advance(actions, rows, record=True)
        b = ref.advance(actions, rows, record=True)
        np.testing.assert_array_equal(a.event, b.event)
        np.testing.assert_array_equal(a.taken, b.taken)
        np.testing.assert_array_equal(a.infeasible, b.infeasible)
        for k in range(len(rows)):
            np.testing.assert_array_equal(a.trace[k, : a.taken[k]], b.trace[k, : b.taken[k]])
        for name in ("pos", "vel", "steps", "near", "infeasible", "decisions"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)
        np.testing.assert_allclose(fast.energy, ref.energy, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(fast.path_len, ref.path_len, rtol=1e-12)
        running[rows[a.event != 0]] = False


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
