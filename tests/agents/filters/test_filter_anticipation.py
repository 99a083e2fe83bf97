"""Anticipation: the later filters predict with the drift the robot measures and keep clear of
the movers and swarm-mates it senses."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.agents.filters import Anticipation, Decision
from nanonav.agents.filters.swarm import ROBOT_MARGIN_MM
from nanonav.world.conditions.flows import UniformFlow
from nanonav.world.conditions.robots import robot_scene
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import from_dict

PH = PhysicsParams()


def test_it_hands_the_drift_and_the_sensed_swarm_mates_to_the_later_filters(percept_of) -> None:
    swarm = from_dict({
        "format": "nanonav.scene/2", "size": 40.0, "obstacles": [],
        "start": [10.0, 20.0, 20.0], "goal": [30.0, 20.0, 20.0],
        "robots": [{"start": [10.0, 20.0, 20.0], "goal": [30.0, 20.0, 20.0]},
                   {"start": [16.0, 20.0, 20.0], "goal": [5.0, 20.0, 20.0]}],
        "robot_radius": 0.5, "flow": {"type": "uniform", "velocity": [0.0, 0.2, 0.0]}})
    assert isinstance(swarm.flow, UniformFlow)
    percept = percept_of([robot_scene(swarm, k) for k in range(2)],
                         np.array([[10.0, 20.0, 20.0], [16.0, 20.0, 20.0]]),
                         np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]), swarm=swarm)
    decision = Decision(percept, np.zeros((2, 1), np.float32), {}, np.zeros((2, 27)), PH, 4,
                        20.0, sensed=np.array([20.0, 20.0]))
    Anticipation().apply(decision)
    np.testing.assert_allclose(decision.drift, [[0.0, 0.2, 0.0]] * 2)
    bodies = decision.bodies
    assert bodies.radii.shape == (2, 1)
    # The other robot, grown by both bodies and the margin, going on at its velocity plus the
    # drift it measures.
    assert bodies.radii[0, 0] == pytest.approx(0.5 + 0.5 + ROBOT_MARGIN_MM)
    np.testing.assert_allclose(bodies.velocity[0, 0], [-1.0, 0.2, 0.0])
    np.testing.assert_allclose(decision.sensed, 6.0 - (1.0 + ROBOT_MARGIN_MM))


def test_alone_it_keeps_clear_of_the_sensed_movers_only(percept_of) -> None:
    scene = from_dict({
        "format": "nanonav.scene/2", "size": 40.0, "obstacles": [],
        "start": [10.0, 20.0, 20.0], "goal": [30.0, 20.0, 20.0],
        "movers": [{"type": "sphere", "center": [20.0, 20.0, 20.0], "radius": 2.0,
                    "motion": {"type": "linear", "velocity": [0.0, 0.3, 0.0]}}]})
    percept = percept_of([scene], np.array([[10.0, 20.0, 20.0]]))
    decision = Decision(percept, np.zeros((1, 1), np.float32), {}, np.zeros((1, 27)), PH, 4,
                        20.0)
    Anticipation().apply(decision)
    np.testing.assert_allclose(decision.bodies.centers[0, 0], [20.0, 20.0, 20.0])
    np.testing.assert_allclose(decision.bodies.velocity[0, 0], [0.0, 0.3, 0.0])
    assert decision.sensed is None  # nothing to lower
