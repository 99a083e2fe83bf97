"""Moving spheres: wall reflection, oscillation, the exact per-step contact test, kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nanonav.world.conditions.movers import (
    LinearMotion,
    Mover,
    OscillateMotion,
    closest_approach,
    mover_hits,
    mover_hits_compiled,
    mover_position,
    mover_positions,
    mover_positions_compiled,
    pack_movers,
    reflection_times,
)

SIZE = np.array([20.0, 30.0, 25.0])


def random_mover(rng: np.random.Generator, fast: float = 30.0) -> Mover:
    r = float(rng.uniform(0.3, 5.0))
    c = tuple(float(x) for x in rng.uniform(r, SIZE - r))
    if rng.random() < 0.6:
        return Mover(c, r, LinearMotion(tuple(float(v) for v in rng.normal(0, fast, 3))))
    amp = tuple(float(a) for a in rng.normal(0, 6, 3))
    return Mover(c, r, OscillateMotion(amp, float(rng.uniform(0.5, 30)), float(rng.uniform(-7, 7))))


def stepped_reflection(mover: Mover, t_end: float, h: float) -> np.ndarray:
    """An independent reference: integrate the linear mover with small steps, reflecting the
    position and velocity at each wall."""
    r = mover.radius
    x = np.array(mover.center, dtype=np.float64)
    v = np.array(mover.motion.velocity, dtype=np.float64)  # type: ignore[union-attr]
    lo, hi = np.full(3, r), SIZE - r
    for _ in range(round(t_end / h)):
        x = x + v * h
        for k in range(3):
            if x[k] > hi[k]:
                x[k], v[k] = 2 * hi[k] - x[k], -v[k]
            elif x[k] < lo[k]:
                x[k], v[k] = 2 * lo[k] - x[k], -v[k]
    return x


@pytest.mark.parametrize("seed", range(6))
def test_linear_movers_reflect_at_the_walls(seed: int) -> None:
    rng = np.random.default_rng(seed)
    mover = Mover((5.0, 9.0, 20.0), 2.5, LinearMotion(tuple(rng.normal(0, 4, 3))))
    t = np.linspace(0, 60, 6001)
    c = mover_position(mover, t, SIZE)
    assert np.all(c >= mover.radius - 1e-12)
    assert np.all(c <= SIZE - mover.radius + 1e-12)
    # It travels the full span (the triangle wave hits both walls on a fast enough axis).
    k = int(np.argmax(np.abs(mover.motion.velocity) / (SIZE - 5.0)))
    assert c[:, k].min() == pytest.approx(2.5, abs=0.05)
    assert c[:, k].max() == pytest.approx(SIZE[k] - 2.5, abs=0.05)
    for t_end in (7.3, 41.0):
        np.testing.assert_allclose(mover_position(mover, t_end, SIZE),
                                   stepped_reflection(mover, t_end, 1e-3), atol=1e-6)


def test_reflection_times_are_where_the_surface_touches_a_wall() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        mover = random_mover(rng)
        if not isinstance(mover.motion, LinearMotion):
            assert reflection_times(mover, 0.0, 10.0, SIZE).size == 0
            continue
        times = reflection_times(mover, 3.0, 4.0, SIZE)
        assert np.all((times > 3.0) & (times < 4.0)) and np.all(np.diff(times) >= 0)
        c = mover_position(mover, times, SIZE)
        gap = np.minimum(c - mover.radius, SIZE - mover.radius - c).min(axis=1)
        np.testing.assert_allclose(gap, 0.0, atol=1e-9)


def test_a_sphere_as_wide_as_the_workspace_stays_put_on_that_axis() -> None:
    mover = Mover((10.0, 12.0, 12.5), 10.0, LinearMotion((3.0, 1.0, 0.0)))
    c = mover_position(mover, np.linspace(0, 9, 50), SIZE)
    np.testing.assert_allclose(c[:, 0], 10.0)
    assert c[:, 1].min() >= 10.0 and c[:, 1].max() <= 20.0


def test_oscillation_follows_its_formula() -> None:
    mover = Mover((10.0, 15.0, 12.0), 3.0, OscillateMotion((0.0, 8.0, -2.0), 40.0, 0.5))
    t = np.array([0.0, 10.0, 27.5])
    want = np.array(mover.center) + np.outer(np.sin(2 * np.pi * t / 40 + 0.5), [0, 8, -2])
    np.testing.assert_allclose(mover_position(mover, t, SIZE), want, atol=1e-12)


def test_an_oscillating_mover_stays_near_its_chord() -> None:
    """The bound the module docstring quotes for testing oscillating movers on the chord."""
    rng = np.random.default_rng(2)
    for _ in range(40):
        mover = random_mover(rng)
        if isinstance(mover.motion, LinearMotion):
            continue
        t0, dt = float(rng.uniform(0, 100)), float(rng.uniform(0.1, 2.0))
        t = np.linspace(t0, t0 + dt, 2001)
        c = mover_position(mover, t, SIZE)
        chord = c[0] + ((t - t0) / dt)[:, None] * (c[-1] - c[0])
        bound = np.linalg.norm(mover.motion.amplitude) * math.pi**2 * dt**2 / (
            2 * mover.motion.period**2)
        assert np.linalg.norm(c - chord, axis=1).max() <= bound * (1 + 1e-9) + 1e-12


def test_closest_approach_is_the_minimum_over_the_interval() -> None:
    rng = np.random.default_rng(0)
    a0, a1, b0, b1 = rng.normal(0, 5, (4, 400, 3))
    s = np.linspace(0, 1, 4001)[:, None, None]
    sampled = np.linalg.norm((a0 + s * (a1 - a0)) - (b0 + s * (b1 - b0)), axis=-1).min(axis=0)
    exact = closest_approach(a0, a1, b0, b1)
    assert np.all(exact <= sampled + 1e-12)
    np.testing.assert_allclose(exact, sampled, atol=5e-3)


def test_a_fast_mover_cannot_tunnel_through_a_still_robot() -> None:
    # The mover crosses the robot in 1/100 of the step: both ends of the step are far away.
    mover = Mover((2.0, 15.0, 12.0), 1.0, LinearMotion((1000.0, 0.0, 0.0)))
    p = np.array([[10.0, 15.0, 12.0], [10.0, 17.5, 12.0]])
    assert mover_hits(p, p, 0.0, 1.0, [mover], SIZE).tolist() == [0, -1]
    recs, counts = pack_movers([[mover]], [SIZE])
    assert mover_hits_compiled(recs, counts, 0, p, p, 0.0, 1.0).tolist() == [0, -1]
    # The robot's own radius counts: 2.5 mm apart touches at reach 1 + 1.5.
    assert mover_hits(p, p, 0.0, 1.0, [mover], SIZE, robot_radius=1.5).tolist() == [0, 0]


def test_a_reflection_inside_the_step_is_not_cut_short() -> None:
    # x: 17 -> wall contact at 19 (t = 0.2 s) -> back to 11. The chord 17 -> 11 stays 1.5 mm
    # from the robot at 18.5; the true motion reaches 0.5 mm from it.
    mover = Mover((17.0, 15.0, 12.0), 1.0, LinearMotion((10.0, 0.0, 0.0)))
    p = np.array([[18.5, 15.0, 12.0]])
    assert mover_position(mover, 1.0, SIZE)[0] == pytest.approx(11.0)
    assert mover_hits(p, p, 0.0, 1.0, [mover], SIZE).tolist() == [0]
    recs, counts = pack_movers([[mover]], [SIZE])
    assert mover_hits_compiled(recs, counts, 0, p, p, 0.0, 1.0).tolist() == [0]


@pytest.mark.parametrize("seed", range(8))
def test_never_tunnels_against_a_finely_sampled_reference(seed: int) -> None:
    """Fast robots and movers (up to ~100 mm per step, several reflections per step): wherever
    a fine sampling of the step sees contact the test does, and it never reports contact that
    the sampling puts clearly apart (the margin is the motion between two samples). Linear
    movers are sampled on their true (reflected) motion, oscillating ones on the step's chord."""
    rng = np.random.default_rng(seed)
    robot_r = 0.4
    n_samples = 20001
    for _ in range(25):
        mover = random_mover(rng, fast=float(rng.choice([5.0, 40.0, 100.0])))
        t0, dt = float(rng.integers(0, 500)), 1.0
        a = rng.uniform(0, SIZE, (40, 3))
        b = a + rng.normal(0, 10, (40, 3))
        hits = mover_hits(a, b, t0, dt, [mover], SIZE, robot_r)
        recs, counts = pack_movers([[mover]], [SIZE])
        np.testing.assert_array_equal(
            mover_hits_compiled(recs, counts, 0, a, b, t0, dt, robot_r), hits)
        t = np.linspace(t0, t0 + dt, n_samples)
        s = ((t - t0) / dt)[None, :, None]
        if isinstance(mover.motion, LinearMotion):
            c = mover_position(mover, t, SIZE)
        else:  # the contract's model of an oscillating mover within a step: its chord
            c0, c1 = mover_position(mover, [t0, t0 + dt], SIZE)
            c = c0 + s[0] * (c1 - c0)
        d = np.linalg.norm(a[:, None] + s * (b - a)[:, None] - c[None], axis=-1).min(axis=1)
        speed = np.linalg.norm(b - a, axis=1) + np.abs(np.diff(c, axis=0)).sum(1).max() * (
            n_samples - 1)
        slack = speed / (n_samples - 1)
        reach = mover.radius + robot_r
        assert np.all(hits[d <= reach] == 0), "sampled contact missed (tunnelling)"
        assert np.all(hits[d > reach + slack] == -1), "contact reported where none is"


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 6), st.floats(0.0, 1e4), st.floats(0.01, 5.0))
def test_kernel_equals_numpy(seed: int, n_movers: int, t0: float, dt: float) -> None:
    rng = np.random.default_rng(seed)
    slots = [[random_mover(rng) for _ in range(n_movers)], [random_mover(rng)]]
    recs, counts = pack_movers(slots, [SIZE, SIZE])
    n = 120
    slot = rng.integers(0, 2, n)
    a = rng.uniform(0, SIZE, (n, 3))
    b = a + rng.normal(0, 8, (n, 3)) * dt
    fast = mover_hits_compiled(recs, counts, slot, a, b, t0, dt, 0.25)
    for i, movers in enumerate(slots):
        rows = slot == i
        np.testing.assert_array_equal(fast[rows], mover_hits(a[rows], b[rows], t0, dt, movers,
                                                             SIZE, 0.25))
        np.testing.assert_allclose(mover_positions_compiled(recs, counts, i, t0),
                                   mover_positions(movers, t0, SIZE), atol=1e-9 * (1 + t0))


def test_empty_and_first_index() -> None:
    p = np.array([[10.0, 15.0, 12.0]])
    assert mover_hits(p, p, 0.0, 1.0, [], SIZE).tolist() == [-1]
    both = [Mover((10.0, 15.0, 12.0), 1.0, LinearMotion((0.0, 0.0, 0.0)))] * 2
    assert mover_hits(p, p, 0.0, 1.0, both, SIZE).tolist() == [0]
    recs, counts = pack_movers([[], both], [SIZE, SIZE])
    assert recs.shape == (2, 2) and counts.tolist() == [0, 2]
    assert mover_hits_compiled(recs, counts, [0, 1], np.vstack([p, p]), np.vstack([p, p]),
                               0.0, 1.0).tolist() == [-1, 0]
    assert math.isclose(mover_positions_compiled(recs, counts, 1, 3.0)[1, 0], 10.0)
