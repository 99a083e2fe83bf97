"""The swarm rules: encounters with sensed swarm-mates, and the keep-right rule of an isolated
head-on pair."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.agents.filters import Decision, KeepRight, encounters
from nanonav.planners.swarm.orca import right_of
from nanonav.world.conditions.robots import robot_scene
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import from_dict

PH = PhysicsParams()


def _swarm(robots: list[tuple[list[float], list[float]]]):
    return from_dict({
        "format": "nanonav.scene/2", "size": 40.0, "obstacles": [],
        "start": robots[0][0], "goal": robots[0][1],
        "robots": [{"start": a, "goal": b} for a, b in robots], "robot_radius": 0.5})


def _decision(percept_of, swarm, velocities, prefs=None) -> Decision:
    k = len(swarm.robots)
    percept = percept_of([robot_scene(swarm, j) for j in range(k)],
                         np.array([r.start for r in swarm.robots]), np.array(velocities),
                         swarm=swarm)
    q = np.zeros((k, 27)) if prefs is None else prefs
    return Decision(percept, np.zeros((k, 1), np.float32), {}, q, PH, 4, 20.0)


def test_encounters_find_the_head_on_swarm_mate_and_its_closest_approach(percept_of) -> None:
    """Robots 0 and 1 close head-on at 1 mm/s each, 10 mm apart: they meet in 5 s, dead on.
    Robot 2 flies parallel to robot 0, 6 mm to the side: no conflict, not head-on."""
    swarm = _swarm([([10.0, 20.0, 20.0], [30.0, 20.0, 20.0]),
                    ([20.0, 20.0, 20.0], [5.0, 20.0, 20.0]),
                    ([10.0, 26.0, 20.0], [30.0, 26.0, 20.0])])
    enc = encounters(_decision(percept_of, swarm, [[1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0]]))
    # Robot 0's swarm-mates in row order: robot 1 (k=0) and robot 2 (k=1).
    assert enc.seen[0].all()
    assert enc.t[0, 0] == pytest.approx(5.0) and enc.miss[0, 0] == pytest.approx(0.0)
    assert enc.facing[0, 0] and not enc.facing[0, 1]
    assert enc.miss[0, 1] == pytest.approx(6.0) and enc.contact[0, 1] == pytest.approx(1.0)


def test_encounters_leave_out_a_swarm_mate_beyond_the_sensors(percept_of) -> None:
    swarm = _swarm([([5.0, 20.0, 20.0], [30.0, 20.0, 20.0]),
                    ([35.0, 20.0, 20.0], [10.0, 20.0, 20.0])])  # 30 mm apart: beyond 20 mm
    enc = encounters(_decision(percept_of, swarm, [[1.0, 0, 0], [-1.0, 0, 0]]))
    assert enc is not None and not enc.seen.any()


def test_an_isolated_head_on_pair_passes_on_the_right_and_a_crowd_does_not(percept_of) -> None:
    pair = _swarm([([10.0, 20.0, 20.0], [30.0, 20.0, 20.0]),
                   ([20.0, 20.0, 20.0], [5.0, 20.0, 20.0])])
    decision = _decision(percept_of, pair, [[1.0, 0, 0], [-1.0, 0, 0]])
    KeepRight(0.5).apply(decision)
    moves = decision.ends() - decision.percept.position[:, None, :]
    for k, other in ((0, 1), (1, 0)):
        side = right_of(decision.percept.position[other] - decision.percept.position[k])
        chosen = moves[k, decision.prefs[k].argmax()]
        assert chosen @ side == pytest.approx((moves[k] @ side).max())  # furthest to its right
    # Mirror images: the two step to opposite sides, so they pass.
    a, b = (moves[k, decision.prefs[k].argmax()] for k in (0, 1))
    assert a[1:] @ b[1:] < 0
    crowd = _swarm([([10.0, 20.0, 20.0], [30.0, 20.0, 20.0]),
                    ([20.0, 20.0, 20.0], [5.0, 20.0, 20.0]),
                    ([10.0, 26.0, 20.0], [30.0, 26.0, 20.0])])
    q = np.random.default_rng(1).normal(size=(3, 27))
    decision = _decision(percept_of, crowd, [[1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0]], q.copy())
    KeepRight(0.5).apply(decision)
    np.testing.assert_array_equal(decision.prefs, q)  # others break the symmetry
