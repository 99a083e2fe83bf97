"""The collision shield: its compiled look-ahead equals the NumPy reference, and it replaces a
choice after which the robot could not stop before what it knows or senses."""

from __future__ import annotations

import numpy as np

from nanonav.agents.filters import Decision, Shield
from nanonav.agents.filters.shield import Lookahead, slack, slack_reference
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.physics import ACTION_DIRECTIONS, NOOP_ACTION, PhysicsParams
from nanonav.world.scenes import Box, Scene
from nanonav.world.sensing import KnownMap, SensedBodies, Sensing

PH = PhysicsParams()
LOOK = Lookahead(PH, interval=4)


def _velocities(rng: np.random.Generator, m: int) -> np.ndarray:
    vel = rng.normal(size=(m, 3))
    return vel * rng.uniform(0.0, PH.v_max, (m, 1)) / np.linalg.norm(vel, axis=1, keepdims=True)


def test_compiled_shield_slack_equals_the_numpy_reference() -> None:
    scenes = [generate(ScenarioSpec(size=50.0, kind="mixed", difficulty="difficult", seed=s))
              for s in range(3)]
    known = KnownMap(scenes, "map")
    rng = np.random.default_rng(5)
    idx = rng.integers(0, 3, 25)
    pos = rng.uniform(2.0, 48.0, (25, 3))  # some inside boxes: signed distances there
    vel = _velocities(rng, 25)
    acts = np.broadcast_to(np.arange(27), (25, 27))
    fast = slack(LOOK, known, idx, pos, vel, acts)
    np.testing.assert_allclose(fast, slack_reference(LOOK, known, idx, pos, vel, acts), rtol=0,
                               atol=1e-9)
    assert (fast > 0).any() and (fast <= 0).any()  # the sample has both safe and unsafe ones
    drift = rng.normal(0.0, PH.v_max, (25, 3))  # in a flow: the same, every step carried along
    np.testing.assert_allclose(slack(LOOK, known, idx, pos, vel, acts, drift),
                               slack_reference(LOOK, known, idx, pos, vel, acts, drift),
                               rtol=0, atol=1e-9)
    bodies = SensedBodies(rng.uniform(2.0, 48.0, (25, 2, 3)), rng.uniform(1.0, 4.0, (25, 2)),
                          rng.normal(0.0, PH.v_max, (25, 2, 3)))  # ... and among movers
    np.testing.assert_allclose(slack(LOOK, known, idx, pos, vel, acts, drift, bodies),
                               slack_reference(LOOK, known, idx, pos, vel, acts, drift, bodies),
                               rtol=0, atol=1e-9)


def test_the_shield_counts_the_drift_that_carries_a_robot_into_a_wall() -> None:
    """At rest 1 mm from a wall with a flow of v_max towards it, waiting is unsafe; in still
    water it is safe. A mover coming at the robot makes waiting unsafe, one leaving does not."""
    scene = Scene((20.0,) * 3, (), (), (1.0 + PH.d_safe, 10.0, 10.0), (15.0, 10.0, 10.0))
    known = KnownMap([scene], "map")
    pos, rest, keep, one = (np.array([[1.0, 10.0, 10.0]]), np.zeros((1, 3)),
                            np.array([[NOOP_ACTION]]), np.array([0]))
    still = slack(LOOK, known, one, pos, rest, keep)[0, 0]
    pushed = slack(LOOK, known, one, pos, rest, keep, np.array([[-PH.v_max, 0.0, 0.0]]))[0, 0]
    assert still > 0.0 > pushed
    coming = SensedBodies(np.array([[[1.0, 13.5, 10.0]]]), np.array([[0.5]]),
                          np.array([[[0.0, -2 * PH.v_max, 0.0]]]))
    leaving = coming._replace(velocity=-coming.velocity)
    assert slack(LOOK, known, one, pos, rest, keep, None, coming)[0, 0] < 0.0
    assert slack(LOOK, known, one, pos, rest, keep, None, leaving)[0, 0] > 0.0


def _wall() -> Scene:
    # A slab across the cube at x in [30, 40]; start at x = 26, the goal beyond it.
    return Scene(size=(100.0, 100.0, 100.0), spheres=(),
                 boxes=(Box((30.0, 0.0, 0.0), (40.0, 100.0, 60.0)),),
                 start=(26.0, 50.0, 50.0), goal=(80.0, 50.0, 50.0))


def _shielded(percept, sensed: float | None) -> Decision:
    q = np.zeros((1, 27))
    q[0, NOOP_ACTION] = 1.0  # the policy wants to keep flying at +1 mm/s into the slab
    decision = Decision(percept, np.zeros((1, 1), np.float32), {}, q, PH, 4, 20.0,
                        sensed=None if sensed is None else np.array([sensed]))
    Shield().apply(decision)
    return decision


def test_shield_replaces_an_action_that_cannot_stop_before_an_obstacle(percept_of) -> None:
    ahead = np.array([[PH.v_max, 0.0, 0.0]])
    near = _shielded(percept_of([_wall()], np.array([[26.0, 50.0, 50.0]]), ahead), 4.0)
    assert list(near.replaced) == [0] and near.actions[0] != NOOP_ACTION
    assert ACTION_DIRECTIONS[near.actions[0]][0] == -1  # it brakes along x
    far = _shielded(percept_of([_wall()], np.array([[5.0, 50.0, 50.0]]), ahead), 20.0)
    assert len(far.replaced) == 0 and far.actions[0] == NOOP_ACTION  # the policy's choice


def test_at_local_the_shield_reads_what_the_sensors_have_seen(percept_of) -> None:
    """A robot at ``local`` with 5 mm sensors knows nothing of the slab from where it starts;
    from 4 mm before it, its sensors have seen it and the shield brakes."""
    ahead = np.array([[PH.v_max, 0.0, 0.0]])
    local = Sensing("local", 5.0)
    scene = Scene((100.0,) * 3, (), (Box((30.0, 0.0, 0.0), (40.0, 100.0, 60.0)),),
                  (20.0, 50.0, 50.0), (80.0, 50.0, 50.0))
    unseen = percept_of([scene], np.array([[26.0, 50.0, 50.0]]), ahead,
                        sensing=Sensing("local", 3.0))
    assert unseen.known.scenes[0].boxes == ()  # 4 mm away, beyond a 3 mm reach
    assert _shielded(unseen, None).actions[0] == NOOP_ACTION  # nothing known: it flies on
    seen = percept_of([scene], np.array([[26.0, 50.0, 50.0]]), ahead, sensing=local)
    assert len(seen.known.scenes[0].boxes) == 1
    assert _shielded(seen, None).actions[0] != NOOP_ACTION
