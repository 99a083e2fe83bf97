"""Moving spheres: wall reflection, oscillation, the exact per-step contact test, kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nanonav.world.conditions.movers import (
    CHORD_TOLERANCE_MM,
    MAX_REFLECTIONS,
    MAX_SUBSTEPS,
    LinearMotion,
    Mover,
    OscillateMotion,
    band_axes,
    chord_deviation,
    chord_substeps,
    closest_approach,
    linear_step_pieces,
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
    period = float(np.exp(rng.uniform(np.log(0.1), np.log(30.0))))
    return Mover(c, r, OscillateMotion(amp, period, float(rng.uniform(-7, 7))))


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


def test_an_oscillating_mover_stays_within_its_chord_deviation() -> None:
    """The bound the contact test widens each chord by (module docstring), on whole steps and
    on sub-steps, periods from 0.1 s to 30 s: the true sine never leaves the chord of a piece
    of length h by more than chord_deviation(|A|, omega, h)."""
    rng = np.random.default_rng(2)
    for _ in range(60):
        amp = rng.normal(0, 6, 3)
        mover = Mover((10.0, 15.0, 12.0), 1.0, OscillateMotion(
            tuple(amp), float(np.exp(rng.uniform(np.log(0.1), np.log(30.0)))),
            float(rng.uniform(-7, 7))))
        t0, h = float(rng.uniform(0, 100)), float(rng.choice([1.0, rng.uniform(0.001, 2.0)]))
        t = np.linspace(t0, t0 + h, 2001)
        c = mover_position(mover, t, SIZE)
        chord = c[0] + ((t - t0) / h)[:, None] * (c[-1] - c[0])
        bound = chord_deviation(float(np.linalg.norm(amp)), 2 * math.pi / mover.motion.period, h)
        assert np.linalg.norm(c - chord, axis=1).max() <= bound * (1 + 1e-9) + 1e-12


def test_sub_steps_keep_the_chord_deviation_within_the_tolerance() -> None:
    for amp, period in [(15.0, 1.0), (15.0, 40.0), (0.0004, 0.01), (30.0, 0.1), (1e-9, 1e-6)]:
        omega = 2 * math.pi / period
        n, dev = chord_substeps(amp, omega, 1.0)
        assert 1 <= n <= MAX_SUBSTEPS and dev <= CHORD_TOLERANCE_MM
        assert dev == chord_deviation(amp, omega, 1.0 / n)
        if n > 1:  # and no fewer would do
            assert chord_deviation(amp, omega, 1.0 / (n - 1)) > CHORD_TOLERANCE_MM
    assert chord_substeps(15.0, 2 * math.pi, 1.0)[0] == 273  # the docstring's 1 s gate
    assert chord_substeps(15.0, 2 * math.pi / 40, 1.0)[0] == 7  # and 40 s gate
    # Past MAX_SUBSTEPS the deviation is what the sub-steps leave (the reach widens by it).
    n, dev = chord_substeps(500.0, 2 * math.pi / 0.01, 1.0)
    assert n == MAX_SUBSTEPS and dev == chord_deviation(500.0, 2 * math.pi / 0.01,
                                                        1.0 / MAX_SUBSTEPS) > CHORD_TOLERANCE_MM


def _hits_and_sampled_distance(mover, a, b, t0, dt, robot_r, n_samples):
    """The reference's contacts of steps a -> b over [t0, t0 + dt] (the compiled test asserted
    equal to them), the mover's true centre at ``n_samples`` times of the step, and each step's
    minimum sampled centre distance to it."""
    hits = mover_hits(a, b, t0, dt, [mover], SIZE, robot_r)
    recs, counts = pack_movers([[mover]], [SIZE])
    np.testing.assert_array_equal(
        mover_hits_compiled(recs, counts, 0, a, b, t0, dt, robot_r), hits)
    t = np.linspace(t0, t0 + dt, n_samples)
    s = ((t - t0) / dt)[None, :, None]
    c = mover_position(mover, t, SIZE)
    d = np.linalg.norm(a[:, None] + s * (b - a)[:, None] - c[None], axis=-1).min(axis=1)
    return hits, c, d


@pytest.mark.parametrize("seed", range(6))
def test_oscillator_contact_against_a_finely_sampled_sine(seed: int) -> None:
    """Oscillators with periods from 0.1 dt to 5 dt and swings up to 30 mm, robots flying
    through their paths: the compiled test equals the NumPy reference; every contact a fine
    sampling of the true sine sees is found; and no contact is reported where the sampling
    keeps the pair farther apart than reach + 2 CHORD_TOLERANCE_MM + slack. That is the
    tolerance the test allows: the module reports contact up to twice the chord deviation
    (each chord widened by it, the sine up to it inside), and the sampling's minimum lies
    above the true one by at most ``slack``, half the relative travel between two samples.
    Swings stay within 30 mm so the sub-steps never reach MAX_SUBSTEPS (dev <= tolerance)."""
    rng = np.random.default_rng(seed)
    robot_r, dt, n_samples = 0.4, float(rng.choice([1.0, 0.5])), 40001
    checked = missed_by_the_chord = 0
    for _ in range(12):
        amp = rng.normal(0, 1, 3)
        amp *= rng.uniform(0.5, 30.0) / np.linalg.norm(amp)
        period = float(dt * np.exp(rng.uniform(np.log(0.1), np.log(5.0))))
        mover = Mover((10.0, 15.0, 12.0), float(rng.uniform(0.3, 4.0)),
                      OscillateMotion(tuple(amp), period, float(rng.uniform(-7, 7))))
        t0 = float(rng.integers(0, 500)) * dt
        # Robots near the mover's segment, so that many steps come close to contact.
        a = (np.array(mover.center) + rng.uniform(-1, 1, (30, 1)) * amp
             + rng.normal(0, mover.radius + 1.0, (30, 3)))
        b = a + rng.normal(0, 1.5, (30, 3))
        hits, c, d = _hits_and_sampled_distance(mover, a, b, t0, dt, robot_r, n_samples)
        omega = 2 * math.pi / period
        speed = np.linalg.norm(b - a, axis=1) / dt + np.linalg.norm(amp) * omega
        slack = 0.5 * speed * dt / (n_samples - 1)
        reach = mover.radius + robot_r
        assert np.all(hits[d <= reach] == 0), "sampled contact missed"
        assert np.all(hits[d > reach + 2 * CHORD_TOLERANCE_MM + slack] == -1), \
            "contact reported where none is"
        checked += int(np.sum((d <= reach) | (d > reach + 2 * CHORD_TOLERANCE_MM + slack)))
        chord = closest_approach(a, b, c[0], c[-1])  # the step's chord alone, as before
        missed_by_the_chord += int(np.sum((d <= reach) & (chord > reach)))
    assert checked >= 300
    assert missed_by_the_chord > 0  # the sample holds contacts a step's chord cannot see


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
    the sampling puts clearly apart (the margin is the motion between two samples, and for an
    oscillator twice the chord tolerance). Every mover is sampled on its true motion."""
    rng = np.random.default_rng(seed)
    robot_r = 0.4
    n_samples = 20001
    for _ in range(25):
        mover = random_mover(rng, fast=float(rng.choice([5.0, 40.0, 100.0])))
        t0, dt = float(rng.integers(0, 500)), 1.0
        a = rng.uniform(0, SIZE, (40, 3))
        b = a + rng.normal(0, 10, (40, 3))
        hits, c, d = _hits_and_sampled_distance(mover, a, b, t0, dt, robot_r, n_samples)
        speed = np.linalg.norm(b - a, axis=1) + np.abs(np.diff(c, axis=0)).sum(1).max() * (
            n_samples - 1)
        slack = speed / (n_samples - 1)
        if isinstance(mover.motion, OscillateMotion):
            slack = slack + 2 * CHORD_TOLERANCE_MM
        reach = mover.radius + robot_r
        assert np.all(hits[d <= reach] == 0), "sampled contact missed (tunnelling)"
        assert np.all(hits[d > reach + slack] == -1), "contact reported where none is"


@pytest.mark.parametrize("speed", [1e4, 1e9, 1e15])
def test_a_fast_mover_is_walked_in_bounded_pieces(speed: float) -> None:
    """Issue 28: the walk cost grew with the speed (1e9 mm/s: 43 s a flight, 1e15: hung).
    Along x it now sweeps a band; y crosses its span 60 times a step and is walked (as the
    reference's reflection times say); the pieces a step tests stay within
    3 (MAX_REFLECTIONS + 2) + 1 whatever the speed, and the kernel equals the reference."""
    size = np.array([40.0, 30.0, 30.0])
    mover = Mover((20.0, 4.0, 4.0), 2.0, LinearMotion((speed, 60 * 26.0, 0.0)))
    assert band_axes(mover, 1.0, size).tolist() == [True, False, False]
    recs, counts = pack_movers([[mover]], [size])
    rng = np.random.default_rng(0)
    a = np.column_stack([rng.uniform(0, 40, 20), rng.uniform(0, 30, 20), rng.uniform(9, 28, 20)])
    b = a + rng.normal(0, 1.0, (20, 3))
    hits = mover_hits(a, b, 7.0, 1.0, [mover], size, 0.5)
    np.testing.assert_array_equal(mover_hits_compiled(recs, counts, 0, a, b, 7.0, 1.0, 0.5),
                                  hits)
    assert np.all(hits == -1)  # z keeps them apart: every step is walked to its end
    reflections = reflection_times(mover, 7.0, 8.0, size)
    assert 59 <= len(reflections) <= 61  # y's, not x's
    for i in range(len(a)):
        pieces = linear_step_pieces(recs[0, 0], *a[i], *b[i], 7.0, 1.0, 0.5)
        assert len(reflections) + 1 <= pieces <= len(reflections) + 3  # + x's band edges
        assert pieces <= 3 * (MAX_REFLECTIONS + 2) + 1


@pytest.mark.parametrize("seed", range(3))
def test_a_band_axis_never_misses_a_contact(seed: int) -> None:
    """A mover with 0.5 mm of room along x crosses it 200 times a step: that band axis is
    taken as filling its span, so every contact a fine sampling of the true motion sees is
    found, and one is reported only within the band's width (plus the sampling slack)."""
    rng = np.random.default_rng(seed)
    size = np.array([8.5, 30.0, 30.0])
    mover = Mover((4.0, 15.0, 15.0), 4.0, LinearMotion((100.0, float(rng.uniform(-3, 3)),
                                                         float(rng.uniform(-3, 3)))))
    assert band_axes(mover, 1.0, size).tolist() == [True, False, False]
    a = np.column_stack([rng.uniform(0, 8.5, 200), rng.uniform(5, 25, 200),
                         rng.uniform(5, 25, 200)])
    b = a + rng.normal(0, 1.0, (200, 3))
    hits = mover_hits(a, b, 3.0, 1.0, [mover], size, 0.3)
    recs, counts = pack_movers([[mover]], [size])
    np.testing.assert_array_equal(mover_hits_compiled(recs, counts, 0, a, b, 3.0, 1.0, 0.3),
                                  hits)
    n_samples = 400001
    t = np.linspace(3.0, 4.0, n_samples)
    c = mover_position(mover, t, size)
    d = np.array([np.linalg.norm(a[i] + ((t - 3.0)[:, None]) * (b[i] - a[i]) - c,
                                 axis=1).min() for i in range(len(a))])
    slack = 0.5 * (np.linalg.norm(b - a, axis=1) + 101.0) / (n_samples - 1)
    reach = mover.radius + 0.3
    assert np.all(hits[d <= reach] == 0), "sampled contact missed"
    assert np.all(hits[d > reach + 0.5 + slack] == -1), "contact reported beyond the band"
    assert (d <= reach).sum() > 5 and (d > reach + 0.5 + slack).sum() > 5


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
