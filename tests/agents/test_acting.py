"""The plan-time action rules: the goal tie-break and the shield's compiled look-ahead."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.agents.acting import Shield, goal_distance_after, prefer_goal
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.physics import ACTION_DIRECTIONS, NOOP_ACTION, PhysicsParams
from nanonav.world.scenes import Scene
from nanonav.world.sensing import SensedBodies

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


def test_compiled_shield_slack_equals_the_numpy_reference() -> None:
    scenes = [generate(ScenarioSpec(size=50.0, kind="mixed", difficulty="difficult", seed=s))
              for s in range(3)]
    shield = Shield(scenes, PH, interval=4, sensing_range_mm=20.0)
    rng = np.random.default_rng(5)
    idx = rng.integers(0, 3, 25)
    pos = rng.uniform(2.0, 48.0, (25, 3))
    _, vel = _random_state(rng, 25)
    acts = np.broadcast_to(np.arange(27), (25, 27))
    fast = shield.slack(idx, pos, vel, acts)
    ref = shield.slack_reference(idx, pos, vel, acts)
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9)
    assert (fast > 0).any() and (fast <= 0).any()  # the sample has both safe and unsafe ones
    drift = rng.normal(0.0, PH.v_max, (25, 3))  # in a flow: the same, every step carried along
    fast = shield.slack(idx, pos, vel, acts, drift)
    np.testing.assert_allclose(fast, shield.slack_reference(idx, pos, vel, acts, drift), rtol=0,
                               atol=1e-9)
    movers = SensedBodies(rng.uniform(2.0, 48.0, (25, 2, 3)), rng.uniform(1.0, 4.0, (25, 2)),
                          rng.normal(0.0, PH.v_max, (25, 2, 3)))  # ... and among movers
    fast = shield.slack(idx, pos, vel, acts, drift, movers)
    np.testing.assert_allclose(fast, shield.slack_reference(idx, pos, vel, acts, drift, movers),
                               rtol=0, atol=1e-9)


def test_the_shield_counts_the_drift_that_carries_a_robot_into_a_wall() -> None:
    """At rest 1 mm from a wall with a flow of v_max towards it, waiting is unsafe; in still
    water it is safe."""
    scene = Scene((20.0,) * 3, (), (), (1.0 + PH.d_safe, 10.0, 10.0), (15.0, 10.0, 10.0))
    shield = Shield([scene], PH, interval=4, sensing_range_mm=20.0)
    pos = np.array([[1.0, 10.0, 10.0]])
    keep = np.array([[NOOP_ACTION]])
    still = shield.slack(np.array([0]), pos, np.zeros((1, 3)), keep)[0, 0]
    pushed = shield.slack(np.array([0]), pos, np.zeros((1, 3)), keep,
                          np.array([[-PH.v_max, 0.0, 0.0]]))[0, 0]
    assert still > 0.0 > pushed
    # A mover 3 mm away coming at the robot at 2 v_max will reach it within the look-ahead.
    coming = SensedBodies(np.array([[[1.0, 13.5, 10.0]]]), np.array([[0.5]]),
                          np.array([[[0.0, -2 * PH.v_max, 0.0]]]))
    leaving = coming._replace(velocity=-coming.velocity)
    assert shield.slack(np.array([0]), pos, np.zeros((1, 3)), keep, None, coming)[0, 0] < 0.0
    assert shield.slack(np.array([0]), pos, np.zeros((1, 3)), keep, None, leaving)[0, 0] > 0.0


def test_registered_planners_use_the_tie_break_and_reject_a_negative_tolerance() -> None:
    import nanonav.agents.planner  # noqa: F401  (registers dqn/idqn)
    from nanonav.agents.acting import TOLERANCE_DEFAULT
    from nanonav.agents.planner import LearnedPlanner
    from nanonav.planners import make_planner

    assert make_planner("idqn").tolerance == TOLERANCE_DEFAULT > 0
    assert make_planner("idqn", tolerance=0.0).tolerance == 0.0
    with pytest.raises(ValueError, match="tolerance"):
        LearnedPlanner.from_checkpoint("idqn", tolerance=-1.0)


def test_eval_cli_refuses_a_negative_tolerance(capsys: pytest.CaptureFixture[str]) -> None:
    from nanonav.cli import main

    assert main(["eval", "idqn", "--episodes", "1", "--tolerance", "-0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tolerance" in err[0]


def test_plan_cli_passes_the_learned_options(tmp_path, capsys: pytest.CaptureFixture[str]
                                             ) -> None:
    import json

    from nanonav.cli import main

    scene = generate(ScenarioSpec(size=50.0, kind="mixed", difficulty="simple", seed=4))
    path = tmp_path / "scene.json"
    scene.save(path)
    out = {}
    for label, flags in (("planner", []), ("bare", ["--no-shield", "--tolerance", "0"])):
        assert main(["plan", str(path), "--planner", "idqn", "--json", *flags]) == 0
        out[label] = json.loads(capsys.readouterr().out)
        assert out[label]["path"][0] == pytest.approx(list(scene.start), abs=1e-6)
    assert out["planner"]["path"] != out["bare"]["path"]  # the options reached the planner
