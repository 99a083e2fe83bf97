"""The route tie-break: among near-greedy actions, the one ending lowest on the cost to go; it
stands aside while a mover is in sensing range."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.agents.filters import Decision, RouteTieBreak
from nanonav.env.observations import MOVER_TOKEN
from nanonav.world.costfield import RowFields
from nanonav.world.physics import ACTION_DIRECTIONS, PhysicsParams
from nanonav.world.scenes import Box, Scene

PH = PhysicsParams()
# A wall between start and goal, open above z = 30: the route climbs, the straight line does not.
WALL = Scene((50.0,) * 3, (), (Box((20.0, 0.0, 0.0), (24.0, 50.0, 30.0)),), (10.0, 25.0, 10.0),
             (40.0, 25.0, 10.0))


def _decision(percept_of, obs=None, layout=None) -> Decision:
    percept = percept_of([WALL], np.array([[14.0, 25.0, 10.0]]))
    fields = RowFields(1)
    fields.assign(np.array([0]), [WALL], percept.position)
    obs = np.zeros((1, MOVER_TOKEN), np.float32) if obs is None else obs
    return Decision(percept, obs, layout or {}, np.zeros((1, 27)), PH, 4, 20.0, fields=fields)


def test_the_route_tie_break_climbs_over_the_wall_not_into_it(percept_of) -> None:
    decision = _decision(percept_of)
    RouteTieBreak(0.5).apply(decision)
    chosen = ACTION_DIRECTIONS[decision.prefs[0].argmax()]
    assert chosen[2] == 1  # up, where the way round the wall goes
    cost, _ = decision.fields.read(np.zeros(27, np.int64), decision.ends()[0])
    assert cost[decision.prefs[0].argmax()] == pytest.approx(cost.min())


def test_it_stands_aside_while_a_mover_is_sensed(percept_of) -> None:
    obs = np.zeros((1, MOVER_TOKEN), np.float32)
    obs[0, MOVER_TOKEN - 1] = 1.0  # a mover token present
    decision = _decision(percept_of, obs, {"movers": slice(0, MOVER_TOKEN)})
    RouteTieBreak(0.5).apply(decision)
    np.testing.assert_array_equal(decision.prefs, np.zeros((1, 27)))  # the network's choice


def test_it_needs_a_cost_field(percept_of) -> None:
    decision = _decision(percept_of)
    decision.fields = None
    with pytest.raises(ValueError, match="cost field"):
        RouteTieBreak(0.5).apply(decision)
