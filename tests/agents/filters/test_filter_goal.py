"""The goal tie-break: among near-greedy actions, the one whose decision ends nearest the goal."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.agents.filters import Decision, GoalTieBreak, prefer_goal
from nanonav.agents.filters.goal import goal_distance_after
from nanonav.world.physics import ACTION_DIRECTIONS, NOOP_ACTION, PhysicsParams
from nanonav.world.scenes import Scene

PH = PhysicsParams()


def _random_state(rng: np.random.Generator, m: int) -> tuple[np.ndarray, np.ndarray]:
    rel = rng.uniform(-30.0, 30.0, (m, 3))
    vel = rng.normal(size=(m, 3))
    vel *= rng.uniform(0.0, PH.v_max, (m, 1)) / np.linalg.norm(vel, axis=1, keepdims=True)
    return rel, vel


def test_tie_break_takes_the_candidate_nearest_the_goal_and_keeps_the_rest_in_q_order() -> None:
    rng = np.random.default_rng(3)
    rel, vel = _random_state(rng, 40)
    q = rng.normal(size=(40, 27))
    tol = 0.5
    prefs = prefer_goal(q, rel, vel, PH, 4, tol)
    dist = goal_distance_after(rel, vel, PH, 4)
    cand = q >= q.max(axis=1, keepdims=True) - tol
    for i in range(40):
        chosen = prefs[i].argmax()
        assert cand[i, chosen]
        assert dist[i, chosen] == pytest.approx(dist[i][cand[i]].min())
        others = ~cand[i]
        np.testing.assert_array_equal(prefs[i][others], q[i][others])  # untouched order
        assert prefs[i][cand[i]].min() > q[i].max()  # candidates rank first
    assert np.any(prefs.argmax(axis=1) != q.argmax(axis=1))  # it does change choices


def test_zero_tolerance_is_the_greedy_policy() -> None:
    rng = np.random.default_rng(4)
    rel, vel = _random_state(rng, 30)
    q = rng.normal(size=(30, 27))
    np.testing.assert_array_equal(prefer_goal(q, rel, vel, PH, 4, 0.0).argmax(axis=1),
                                  q.argmax(axis=1))


def test_tie_break_heads_for_a_goal_straight_ahead() -> None:
    # Cruising along +x with the goal 20 mm ahead and all Q-values equal: keep going.
    prefs = prefer_goal(np.zeros((1, 27)), np.array([[20.0, 0.0, 0.0]]),
                        np.array([[PH.v_max, 0.0, 0.0]]), PH, 4, 0.1)
    a = prefs[0].argmax()
    assert a == NOOP_ACTION or tuple(ACTION_DIRECTIONS[a]) == (1, 0, 0)


def test_the_filter_ranks_a_decisions_preferences_from_its_percept(percept_of) -> None:
    scene = Scene((50.0,) * 3, (), (), (10.0, 25.0, 25.0), (40.0, 25.0, 25.0))
    percept = percept_of([scene], np.array([[10.0, 25.0, 25.0]]), np.array([[0.0, 0.6, 0.0]]))
    q = np.random.default_rng(0).normal(0.0, 0.01, (1, 27))
    decision = Decision(percept, np.zeros((1, 1), np.float32), {}, q, PH, 4, 20.0)
    GoalTieBreak(0.5).apply(decision)
    np.testing.assert_array_equal(
        decision.prefs, prefer_goal(q, percept.goal - percept.position, percept.velocity, PH, 4,
                                    0.5))
    assert ACTION_DIRECTIONS[decision.prefs.argmax()][0] == 1  # towards the goal along +x
