"""Physics: derived quantities, the drive limit, energy, noise and episode-ending events."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nanonav.world.geometry import Obstacles, pack_obstacles
from nanonav.world.physics import (
    ACTION_DIRECTIONS,
    BOLTZMANN,
    N_ACTIONS,
    NOOP_ACTION,
    Event,
    PhysicsParams,
    apply_action,
    step,
)

pytestmark = pytest.mark.filterwarnings("error")
SETTINGS = settings(max_examples=40, deadline=None)
P = PhysicsParams()
SIZE = np.array([100.0, 100.0, 100.0])
EMPTY = Obstacles.build()


def run(pos, vel, energy, actions, goal, *, obstacles=EMPTY, size=SIZE, params=P, seed=0,
        flow=None):
    """One physics step with array-friendly defaults."""
    return step(
        np.atleast_2d(np.asarray(pos, dtype=float)),
        np.atleast_2d(np.asarray(vel, dtype=float)),
        np.atleast_1d(np.asarray(energy, dtype=float)),
        np.atleast_1d(np.asarray(actions)),
        np.asarray(goal, dtype=float),
        obstacles=obstacles,
        size=size,
        params=params,
        rng=np.random.default_rng(seed),
        flow=flow,
    )


# ------------------------------------------------------------------ parameters


def test_derived_quantities_follow_from_the_physical_inputs() -> None:
    # Stokes: 6 pi eta a with eta = 0.69 mPa s, a = 50 nm, in pN s/mm (1 N s/m = 1e9 pN s/mm).
    assert P.k_d == pytest.approx(6 * math.pi * 0.69e-3 * 50e-9 * 1e9, rel=1e-12)
    assert P.k_d == pytest.approx(0.65, abs=0.005)
    assert P.v_max == pytest.approx(P.f_max_pn / P.k_d, rel=1e-12)
    assert P.v_max == pytest.approx(1.0, abs=1e-3)
    # Stokes-Einstein D = k_B T / k_d, m^2/s -> mm^2/s.
    assert P.diffusion == pytest.approx(BOLTZMANN * 310.15 / (P.k_d * 1e-9) * 1e6, rel=1e-12)
    assert 6e-6 < P.diffusion < 7.5e-6
    assert P.noise_std == pytest.approx(math.sqrt(2 * P.diffusion * P.dt), rel=1e-12)
    assert P.idle_power == pytest.approx(0.1 * P.k_d * P.v_max**2)
    # Doubling the radius doubles the drag and halves D and v_max.
    big = PhysicsParams(radius_nm=100.0)
    assert big.k_d == pytest.approx(2 * P.k_d)
    assert big.diffusion == pytest.approx(P.diffusion / 2)
    assert big.v_max == pytest.approx(P.v_max / 2)


def test_step_limit_is_four_lengths_at_top_speed() -> None:
    # ceil(4 L / (v_max dt)): 400 at 100 mm when v_max is exactly 1 mm/s ...
    unit = PhysicsParams(f_max_pn=P.k_d)
    assert unit.v_max == pytest.approx(1.0, rel=1e-12)
    assert unit.step_limit(100.0) == 400
    assert unit.step_limit(50.0) == 200
    assert PhysicsParams(f_max_pn=P.k_d, dt=2.0).step_limit(100.0) == 200
    # ... and with the defaults' v_max = 0.99953 mm/s the ceiling lands one step later.
    assert P.step_limit(100.0) == math.ceil(400.0 / P.v_max) == 401


def test_a_full_budget_drives_three_lengths_at_top_speed() -> None:
    length = 100.0
    e0 = P.energy_budget(length)
    per_step = (P.k_d * P.v_max**2 + P.idle_power) * P.dt / e0
    assert per_step * (3 * length / (P.v_max * P.dt)) == pytest.approx(1.0, rel=1e-12)
    # Fly at v_max (re-centring the robot each step so that it stays inside).
    quiet = PhysicsParams(brownian=False)
    v = np.array([[quiet.v_max, 0.0, 0.0]])
    energy = np.ones(1)
    n_full = math.floor(3 * length / quiet.v_max)  # 300 steps
    for i in range(n_full + 1):
        out = run([50.0, 50.0, 50.0], v, energy, [NOOP_ACTION], [90.0, 90.0, 90.0], params=quiet)
        assert out.energy[0] <= energy[0]
        energy = out.energy
        if i < n_full:
            assert out.event[0] == Event.NONE
    assert out.event[0] == Event.ENERGY and energy[0] == 0.0


def test_energy_is_spent_as_specified() -> None:
    rng = np.random.default_rng(3)
    n = 200
    v = rng.uniform(-0.5, 0.5, (n, 3))
    acts = rng.integers(0, N_ACTIONS, n)
    out = run(np.full((n, 3), 50.0), v, np.ones(n), acts, [90.0, 90.0, 90.0])
    speed = np.linalg.norm(out.velocity, axis=1)
    want = 1.0 - (P.k_d * speed**2 + P.idle_power) * P.dt / P.energy_budget(100.0)
    np.testing.assert_allclose(out.energy, want, rtol=1e-12)
    np.testing.assert_allclose(out.resistance, P.k_d * speed, rtol=1e-12)


def test_energy_budget_is_per_robot_workspace() -> None:
    sizes = np.array([[50.0] * 3, [200.0] * 3])
    out = run(np.full((2, 3), 20.0), np.zeros((2, 3)), np.ones(2), [NOOP_ACTION] * 2,
              [40.0, 40.0, 40.0], size=sizes)
    spent = 1.0 - out.energy
    assert spent[0] == pytest.approx(4.0 * spent[1], rel=1e-12)  # budget scales with L


@pytest.mark.parametrize(
    "field",
    ["radius_nm", "viscosity_mpa_s", "temperature_k", "f_max_pn", "dv", "dt", "goal_radius",
     "budget_lengths", "step_limit_lengths"],
)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, "1", True])
def test_invalid_positive_parameters_name_the_field(field: str, value) -> None:
    with pytest.raises(ValueError, match=rf"PhysicsParams\.{field}:"):
        PhysicsParams(**{field: value})


@pytest.mark.parametrize("field", ["d_safe", "disturbance_d", "idle_power_fraction"])
@pytest.mark.parametrize("value", [-1e-9, math.nan, math.inf, None])
def test_invalid_non_negative_parameters_name_the_field(field: str, value) -> None:
    with pytest.raises(ValueError, match=rf"PhysicsParams\.{field}:"):
        PhysicsParams(**{field: value})
    assert getattr(PhysicsParams(**{field: 0.0}), field) == 0.0  # zero is allowed


def test_invalid_brownian_names_the_field() -> None:
    with pytest.raises(ValueError, match=r"PhysicsParams\.brownian:"):
        PhysicsParams(brownian=1)  # type: ignore[arg-type]


def test_params_are_frozen_and_hashable_and_hold_no_flow() -> None:
    """A flow is a scene's (``Scene.flow``), never a physics parameter: one home."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        P.dt = 2.0  # type: ignore[misc]
    assert hash(PhysicsParams(dt=2.0)) == hash(PhysicsParams(dt=2.0))
    assert "flow" not in {f.name for f in dataclasses.fields(PhysicsParams)}


# ------------------------------------------------------------------ actions


def test_the_27_actions() -> None:
    assert ACTION_DIRECTIONS.shape == (N_ACTIONS, 3) == (27, 3)
    assert len({tuple(a) for a in ACTION_DIRECTIONS}) == 27
    assert set(ACTION_DIRECTIONS.ravel()) == {-1.0, 0.0, 1.0}
    assert np.all(ACTION_DIRECTIONS[NOOP_ACTION] == 0.0)
    np.testing.assert_array_equal(P.action_deltas(), 0.2 * ACTION_DIRECTIONS)


@pytest.mark.parametrize("bad", [-1, 27, 100])
def test_actions_outside_the_space_raise_naming_action(bad: int) -> None:
    with pytest.raises(ValueError, match=rf"^action: .*got {bad}"):
        apply_action(np.zeros((3, 3)), np.array([0, bad, 5]), P)
    with pytest.raises(ValueError, match=r"^action:"):
        run([50.0] * 3, [0.0] * 3, 1.0, [bad], [90.0] * 3)


@pytest.mark.parametrize("bad", [np.array([2.5]), np.array([3.0]), np.array([True]), ["3"]])
def test_non_integer_actions_raise_naming_action(bad) -> None:
    with pytest.raises(ValueError, match=r"^action:"):
        apply_action(np.zeros((1, 3)), bad, P)


def test_one_action_per_robot() -> None:
    with pytest.raises(ValueError, match=r"^action: expected one action per robot"):
        apply_action(np.zeros((3, 3)), np.array([1, 2]), P)
    with pytest.raises(ValueError, match=r"^action:"):
        apply_action(np.zeros((2, 3)), np.array([[1, 2]]), P)
    v, ok = apply_action(np.zeros((2, 3)), np.array(26), P)  # a scalar applies to all
    np.testing.assert_allclose(v, [[0.2] * 3] * 2)
    assert ok.all()


velocity_in_ball = st.tuples(
    st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)
).map(lambda v: np.array(v) * min(1.0, P.v_max / max(np.linalg.norm(v), 1e-12)))


@SETTINGS
@given(v=st.lists(velocity_in_ball, min_size=1, max_size=20), seed=st.integers(0, 2**32))
def test_feasible_exactly_when_the_proposed_speed_meets_the_limit(v: list, seed: int) -> None:
    rng = np.random.default_rng(seed)
    vel = np.array(v)
    acts = rng.integers(0, N_ACTIONS, len(vel))
    proposed = vel + ACTION_DIRECTIONS[acts] * P.dv
    speed = np.linalg.norm(proposed, axis=1)
    new, feasible = apply_action(vel, acts, P)
    clear = np.abs(speed - P.v_max) > 1e-9
    assert np.array_equal(feasible[clear], (speed <= P.v_max)[clear])
    # Feasible: unchanged. Infeasible: scaled back to v_max along the proposed direction.
    np.testing.assert_allclose(new[feasible], proposed[feasible], atol=1e-15)
    scaled = proposed[~feasible] * (P.v_max / speed[~feasible])[:, None]
    np.testing.assert_allclose(new[~feasible], scaled, rtol=1e-12)


@SETTINGS
@given(
    actions=st.lists(st.integers(0, N_ACTIONS - 1), min_size=1, max_size=60),
    n=st.integers(1, 8),
    seed=st.integers(0, 2**32),
)
def test_speed_capped_and_energy_never_rises(actions: list, n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = PhysicsParams(disturbance_d=0.01)
    pos = np.full((n, 3), 50.0)
    vel = np.zeros((n, 3))
    energy = np.ones(n)
    for a in actions:
        acts = np.array([a] * (n - 1) + [int(rng.integers(N_ACTIONS))])
        out = step(pos, vel, energy, acts, np.full(3, 99.0), obstacles=EMPTY, size=SIZE * 10,
                   params=params, rng=rng)
        assert np.all(np.linalg.norm(out.velocity, axis=1) <= P.v_max * (1 + 1e-12))
        assert np.all(out.energy <= energy) and np.all(out.energy >= 0.0)
        pos, vel, energy = out.position, out.velocity, out.energy


# ------------------------------------------------------------------ noise and flow


def test_seeded_noise_is_reproducible() -> None:
    params = PhysicsParams(disturbance_d=0.05)

    def trajectory(seed: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        pos, vel, energy = np.full((4, 3), 50.0), np.zeros((4, 3)), np.ones(4)
        out = []
        for _ in range(20):
            o = step(pos, vel, energy, np.full(4, 22), np.full(3, 99.0), obstacles=EMPTY,
                     size=SIZE, params=params, rng=rng)
            pos, vel, energy = o.position, o.velocity, o.energy
            out.append(pos)
        return np.array(out)

    np.testing.assert_array_equal(trajectory(7), trajectory(7))
    assert not np.array_equal(trajectory(7), trajectory(8))


@pytest.mark.parametrize(("d_extra", "brownian"), [(0.0, True), (0.01, False), (0.3, True)])
def test_noise_spread_is_sqrt_2_d_dt(d_extra: float, brownian: bool) -> None:
    params = PhysicsParams(disturbance_d=d_extra, brownian=brownian, dt=2.0)
    n = 40_000
    start = np.full((n, 3), 50.0)
    out = run(start, np.zeros((n, 3)), np.ones(n), np.full(n, NOOP_ACTION), [90.0] * 3,
              size=SIZE * 10, params=params, seed=11)
    spread = (out.position - start).std(axis=0)
    d = (P.diffusion if brownian else 0.0) + d_extra
    np.testing.assert_allclose(spread, math.sqrt(2 * d * params.dt), rtol=0.03)
    assert abs((out.position - start).mean()) < 4 * math.sqrt(2 * d * params.dt / (3 * n))


def test_without_noise_the_step_is_deterministic_and_exact() -> None:
    params = PhysicsParams(brownian=False)
    out = run([50.0, 50.0, 50.0], [0.2, 0.0, 0.0], 1.0, [26], [90.0] * 3, params=params)
    np.testing.assert_allclose(out.velocity, [[0.4, 0.2, 0.2]])
    np.testing.assert_allclose(out.position, [[50.4, 50.2, 50.2]])


def test_background_flow_adds_drift() -> None:
    params = PhysicsParams(brownian=False, dt=2.0)

    def uniform(p: np.ndarray) -> np.ndarray:
        return np.broadcast_to(np.array([0.1, 0.0, -0.2]), p.shape)

    out = run([50.0] * 3, [0.0] * 3, 1.0, [NOOP_ACTION], [90.0] * 3, params=params,
              flow=uniform)
    np.testing.assert_allclose(out.position, [[50.2, 50.0, 49.6]])
    np.testing.assert_allclose(out.velocity, 0.0)  # the flow carries the robot; v is its own

    def swirl(p: np.ndarray) -> np.ndarray:
        return np.stack([-(p[:, 1] - 50.0), p[:, 0] - 50.0, 0 * p[:, 2]], axis=1) * 0.01

    out = run([[60.0, 50.0, 50.0]], [0.0] * 3, 1.0, [NOOP_ACTION], [90.0] * 3,
              params=PhysicsParams(brownian=False), flow=swirl)
    np.testing.assert_allclose(out.position, [[60.0, 50.1, 50.0]])


# ------------------------------------------------------------------ events


@SETTINGS
@given(
    thickness=st.floats(1e-7, 1e-2),
    dt=st.floats(1.0, 80.0),
    axis=st.integers(0, 2),
    offset=st.floats(0.01, 0.99),
)
def test_a_step_through_a_thin_plate_always_collides(thickness, dt, axis, offset) -> None:
    """At top speed a step covers v_max dt (up to 80 mm here): no thickness is skipped."""
    params = PhysicsParams(brownian=False, dt=dt)
    vel = np.zeros(3)
    vel[axis] = params.v_max  # already at top speed, keep it
    start = np.full(3, 10.0)
    lo = np.full(3, 0.0)
    hi = np.full(3, 100.0)
    lo[axis] = start[axis] + offset * params.v_max * dt
    hi[axis] = lo[axis] + thickness
    plate = Obstacles.build(box_min=[lo], box_max=[hi])
    out = run(start, vel, 1.0, [NOOP_ACTION], [95.0] * 3, obstacles=plate, params=params,
              size=SIZE * 3)
    assert out.event[0] == Event.COLLISION
    assert Event(out.event[0]).reason == "collision"


def test_a_step_through_a_sphere_collides() -> None:
    params = PhysicsParams(brownian=False, dt=30.0)
    ball = Obstacles.build([[30.0, 10.0, 10.0]], [0.5])
    out = run([10.0, 10.0, 10.0], [params.v_max, 0, 0], 1.0, [NOOP_ACTION], [95.0] * 3,
              obstacles=ball, params=params)
    assert out.event[0] == Event.COLLISION


def test_leaving_the_workspace_is_out_of_bounds() -> None:
    params = PhysicsParams(brownian=False)
    pos = np.array([[99.5, 50.0, 50.0], [50.0, 0.3, 50.0], [50.0, 50.0, 50.0], [99.5, 50, 50]])
    vel = np.array([[1.0, 0, 0], [0, -0.8, 0], [0.5, 0, 0], [0.5, 0, 0]]) * params.v_max
    out = run(pos, vel, np.ones(4), np.full(4, NOOP_ACTION), [10.0] * 3, params=params)
    np.testing.assert_array_equal(
        out.event, [Event.OUT_OF_BOUNDS, Event.OUT_OF_BOUNDS, Event.NONE, Event.NONE]
    )
    assert Event.OUT_OF_BOUNDS.reason == "collision"


def test_goal_counts_when_the_segment_passes_through_the_goal_ball() -> None:
    params = PhysicsParams(brownian=False, dt=10.0)
    v = params.v_max
    goal = np.array([55.0, 50.5, 50.0])  # 0.5 mm off the path, mid-step
    out = run([50.0, 50.0, 50.0], [v, 0, 0], 1.0, [NOOP_ACTION], goal, params=params)
    assert out.event[0] == Event.GOAL and Event.GOAL.reason == "goal"
    assert np.linalg.norm(out.position[0] - goal) > params.goal_radius  # flown past it
    miss = run([50.0, 50.0, 50.0], [v, 0, 0], 1.0, [NOOP_ACTION], [55.0, 51.5, 50.0],
               params=params)
    assert miss.event[0] == Event.NONE


def test_worst_event_wins() -> None:
    params = PhysicsParams(brownian=False, dt=20.0)
    wall = Obstacles.build(box_min=[[65.0, 0.0, 0.0]], box_max=[[66.0, 100.0, 100.0]])
    # Passes the goal ball, then hits the plate in the same step: collision.
    out = run([50.0, 50.0, 50.0], [params.v_max, 0, 0], 1.0, [NOOP_ACTION], [55.0, 50.0, 50.0],
              obstacles=wall, params=params)
    assert out.event[0] == Event.COLLISION
    # Reaching the goal on the last drop of energy counts as the goal.
    tiny = run([50.0, 50.0, 50.0], [params.v_max, 0, 0], 1e-6, [NOOP_ACTION],
               [55.0, 50.0, 50.0], params=params)
    assert tiny.energy[0] == 0.0 and tiny.event[0] == Event.GOAL
    flat = run([50.0, 50.0, 50.0], [params.v_max, 0, 0], 1e-6, [NOOP_ACTION],
               [20.0, 50.0, 50.0], params=params)
    assert flat.event[0] == Event.ENERGY and Event.ENERGY.reason == "energy"


def test_batched_obstacles_in_a_step_equal_per_robot_steps() -> None:
    params = PhysicsParams(brownian=False, dt=15.0)
    sets = [
        Obstacles.build(box_min=[[58.0, 0.0, 0.0]], box_max=[[58.001, 100.0, 100.0]]),
        Obstacles.build([[70.0, 50.0, 50.0]], [3.0]),
        Obstacles.build(),
    ]
    pos = np.full((3, 3), 50.0)
    vel = np.tile([params.v_max, 0.0, 0.0], (3, 1))
    batched = run(pos, vel, np.ones(3), np.full(3, NOOP_ACTION), [10.0] * 3,
                  obstacles=pack_obstacles(sets), params=params)
    single = [
        run(pos[i], vel[i], 1.0, [NOOP_ACTION], [10.0] * 3, obstacles=o, params=params).event[0]
        for i, o in enumerate(sets)
    ]
    np.testing.assert_array_equal(batched.event, single)
    np.testing.assert_array_equal(batched.event, [Event.COLLISION, Event.NONE, Event.NONE])


def test_event_reasons_are_the_design_strings() -> None:
    assert {e.reason for e in Event} == {"running", "goal", "collision", "energy", "timeout",
                                         "non_finite"}
    assert Event.STEP_LIMIT.reason == "timeout"
