"""Swarms in the one simulator: lockstep flights, exact robot-robot contact, leaving at the goal."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nanonav.world import kernels
from nanonav.world.conditions.robots import robot_contacts, robot_scene
from nanonav.world.physics import ACTION_DIRECTIONS, Event, PhysicsParams
from nanonav.world.scenes import from_dict
from nanonav.world.simulator import SceneEntry, Simulator, SimulatorError

PLUS_X = int(np.flatnonzero((ACTION_DIRECTIONS == [1, 0, 0]).all(axis=1))[0])
MINUS_X = int(np.flatnonzero((ACTION_DIRECTIONS == [-1, 0, 0]).all(axis=1))[0])
HOLD = int(np.flatnonzero((ACTION_DIRECTIONS == [0, 0, 0]).all(axis=1))[0])


def swarm_scene(robots: list[tuple[list[float], list[float]]], *, size: float = 40.0,
                radius: float = 0.5, **extra) -> object:
    return from_dict({
        "format": "nanonav.scene/2", "size": size, "obstacles": extra.pop("obstacles", []),
        "start": robots[0][0], "goal": robots[0][1],
        "robots": [{"start": s, "goal": g} for s, g in robots], "robot_radius": radius,
        **extra,
    })


def started(scene, backend: str = "numba", seeds: tuple[int, ...] = ()) -> Simulator:
    k = len(scene.robots)
    sim = Simulator(k, PhysicsParams(), interval=4, max_counts=(4, 4), backend=backend)
    sim.seed([np.random.default_rng(s) for s in (seeds or range(k))])
    sim.start_swarm(np.arange(k), SceneEntry.of(scene))
    return sim


def fly_until_done(n: int, decisions: int, decide) -> None:
    """Call ``decide(rows)`` (it flies ``rows`` one decision and returns their events) with
    the robots still flying, at most ``decisions`` times."""
    running = np.ones(n, dtype=bool)
    for _ in range(decisions):
        rows = np.flatnonzero(running)
        if rows.size == 0:
            return
        running[rows[decide(rows) != 0]] = False


HEAD_ON = [([5.0, 20.0, 20.0], [35.0, 20.0, 20.0]), ([35.0, 20.0, 20.0], [5.0, 20.0, 20.0])]


# ------------------------------------------------------------------ the contact test


@st.composite
def steps(draw):
    m = draw(st.integers(1, 7))
    coord = st.floats(-3.0, 3.0, allow_nan=False)
    a = np.array(draw(st.lists(st.tuples(coord, coord, coord), min_size=m, max_size=m)))
    step = st.floats(-2.0, 2.0, allow_nan=False)
    d = np.array(draw(st.lists(st.tuples(step, step, step), min_size=m, max_size=m)))
    group = np.array(draw(st.lists(st.integers(-1, 1), min_size=m, max_size=m)))
    radius = draw(st.floats(0.0, 1.5))
    return group, a, a + d, np.full(m, radius)


@settings(max_examples=300, deadline=None)
@given(steps())
def test_compiled_contacts_equal_the_numpy_reference(case) -> None:
    group, a, b, radius = case
    out = np.empty(len(a), dtype=np.int64)
    kernels.robot_contacts(group, a, b, radius, out)
    assert out.tolist() == robot_contacts(group, a, b, radius).tolist()


def test_contact_is_exact_within_the_step() -> None:
    """Two robots that cross mid-step touch although both ends of the step are far apart."""
    a = np.array([[0.0, 0.0, 0.0], [10.0, 0.4, 0.0]])
    b = np.array([[10.0, 0.0, 0.0], [0.0, 0.4, 0.0]])
    group = np.zeros(2, dtype=np.int64)
    assert robot_contacts(group, a, b, np.full(2, 0.25)).tolist() == [1, 0]
    assert robot_contacts(group, a, b, np.full(2, 0.2)).tolist() == [-1, -1]  # 0.4 is not < 0.4
    assert robot_contacts(np.array([0, 1]), a, b, np.full(2, 0.25)).tolist() == [-1, -1]
    assert robot_contacts(np.array([-1, -1]), a, b, np.full(2, 0.25)).tolist() == [-1, -1]


# ------------------------------------------------------------------ lockstep flights


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_two_robots_head_on_collide(backend: str) -> None:
    sim = started(swarm_scene(HEAD_ON), backend)
    for _ in range(40):
        adv = sim.advance(np.array([PLUS_X, MINUS_X]))
        if adv.event.any():
            break
    assert adv.event.tolist() == [Event.COLLISION, Event.COLLISION]
    assert sim.robot_hit.tolist() == [1, 0]
    # They met in the middle, one step apart at most.
    assert abs(sim.pos[0, 0] - 20.0) < 1.5 and abs(sim.pos[1, 0] - 20.0) < 1.5


def test_point_robots_never_touch() -> None:
    sim = started(swarm_scene(HEAD_ON, radius=0.0))
    for _ in range(40):
        adv = sim.advance(np.array([PLUS_X, MINUS_X]))
        assert not (adv.event == Event.COLLISION).any()
    assert sim.robot_hit.tolist() == [-1, -1]


def test_a_robot_at_its_goal_leaves_the_workspace() -> None:
    """Robot 1 waits on robot 0's line; robot 0's goal is short of it. Once robot 0 is at its
    goal it is gone: robot 1 then flies straight through that point without a contact."""
    robots = [([5.0, 20.0, 20.0], [12.0, 20.0, 20.0]), ([25.0, 20.0, 20.0], [5.0, 20.0, 20.0])]
    sim = started(swarm_scene(robots))
    rows = np.arange(2)
    while True:
        adv = sim.advance(np.array([PLUS_X, HOLD])[rows], rows)
        if adv.event[0] != Event.NONE:
            break
    assert adv.event[0] == Event.GOAL
    parked = sim.pos[0].copy()
    rows = np.array([1])
    for _ in range(60):
        adv = sim.advance(np.array([MINUS_X]), rows)
        if adv.event[0] != Event.NONE:
            break
    assert sim.pos[1, 0] < parked[0]  # robot 1 passed the parked robot's position
    assert adv.event[0] == Event.GOAL and sim.robot_hit.tolist() == [-1, -1]


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("interval", [1, 3])
def test_far_apart_swarm_steps_equal_single_robot_steps(backend: str, interval: int) -> None:
    """Robots that never meet fly exactly as K single robots in K simulators: same positions,
    energy, steps and events, bit for bit (noise on, an obstacle in the way)."""
    robots = [([5.0, 5.0 + 10.0 * k, 5.0], [35.0, 5.0 + 10.0 * k, 35.0]) for k in range(4)]
    scene = swarm_scene(robots, noise={"disturbance_D": 0.01},
                        obstacles=[{"type": "sphere", "center": [20.0, 15.0, 20.0],
                                    "radius": 3.0}])
    sim = started(scene, backend, seeds=(3, 4, 5, 6))
    singles = []
    for k in range(4):
        one = Simulator(1, PhysicsParams(), interval=4, max_counts=(4, 4), backend=backend)
        one.seed([np.random.default_rng(3 + k)])
        one.start(np.arange(1), [SceneEntry.of(robot_scene(scene, k))])
        singles.append(one)
    rng = np.random.default_rng(0)

    def decide(rows):
        acts = rng.integers(0, 27, size=4)
        adv = sim.advance(acts[rows], rows, interval=interval, record=True)
        for n, k in enumerate(rows):
            one = singles[k].advance(acts[k:k + 1], interval=interval, record=True)
            assert adv.event[n] == one.event[0] and adv.taken[n] == one.taken[0]
            assert np.array_equal(adv.trace[n, :adv.taken[n]], one.trace[0, :one.taken[0]])
        return adv.event

    fly_until_done(4, 30, decide)
    for k, one in enumerate(singles):
        assert np.array_equal(sim.pos[k], one.pos[0])
        assert sim.energy[k] == one.energy[0] and sim.steps[k] == one.steps[0]
        assert sim.min_clear[k] == one.min_clear[0] and sim.path_len[k] == one.path_len[0]
    assert (sim.robot_hit == -1).all()


def test_swarm_backends_agree_with_contacts() -> None:
    """A crowded swarm under random actions: the NumPy reference and the kernels give the
    same flights, contacts included."""
    robots = [([5.0 + 6.0 * k, 20.0, 20.0], [5.0 + 6.0 * ((k + 3) % 6), 30.0, 20.0])
              for k in range(6)]
    scene = swarm_scene(robots, radius=1.0)
    sims = [started(scene, b) for b in ("numba", "numpy")]
    rng = np.random.default_rng(1)

    def decide(rows):
        toward = np.where(rows % 2 == 0, PLUS_X, MINUS_X)  # pairs (0, 1), (2, 3), ... meet
        acts = np.where(rng.random(len(rows)) < 0.3, rng.integers(0, 27, size=len(rows)), toward)
        advs = [s.advance(acts, rows, interval=2) for s in sims]
        assert advs[0].event.tolist() == advs[1].event.tolist()
        return advs[0].event

    fly_until_done(6, 40, decide)
    assert np.array_equal(sims[0].pos, sims[1].pos)
    assert sims[0].robot_hit.tolist() == sims[1].robot_hit.tolist()
    assert (sims[0].robot_hit >= 0).any()  # the test met contacts


def test_start_swarm_needs_one_row_per_robot() -> None:
    scene = swarm_scene(HEAD_ON)
    sim = Simulator(3, PhysicsParams())
    with pytest.raises(SimulatorError, match="rows: the swarm has 2 robots"):
        sim.start_swarm(np.arange(3), SceneEntry.of(scene))


def test_a_plain_start_clears_the_swarm() -> None:
    scene = swarm_scene(HEAD_ON)
    sim = started(scene)
    sim.start(np.arange(2), [SceneEntry.of(robot_scene(scene, 0))] * 2)
    assert sim.group.tolist() == [-1, -1]
