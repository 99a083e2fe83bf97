"""The guided navigators' route tie-break: among near-equal Q-values, the action that ends
lowest on the cost to go around obstacles.

Like the goal tie-break (:mod:`nanonav.agents.filters.goal`), but the candidates within
``tolerance`` of the best Q rank by the cost to go (:mod:`nanonav.world.costfield`, over what
the robot knows) where each decision ends, so the tie-break follows the route, not the straight
line into a wall. It stands aside (the network's own choice stands) while a mover is in sensing
range (the route is the static map's, and a gate or mover is what the Q-values are for) and
while a swarm-mate is on a close course: their closest approach within the swarm rules'
horizon under the shield's combined radius plus ``ROUTE_CLEARANCE_MM``. Both rules were chosen
on validation scenes and swarms (docs/design.md). :data:`ROUTE_TOLERANCE` is the guided
navigators' tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanonav.agents.filters.decision import Decision, prefer_lowest
from nanonav.agents.filters.swarm import ROBOT_MARGIN_MM, encounters
from nanonav.agents.filters.swarm import SENSES as SWARM_SENSES
from nanonav.env.observations import MOVER_TOKEN
from nanonav.world.sensing import SensorSuite

FloatArray = NDArray[np.float64]

#: Q tolerance of the guided navigators' route tie-break (reward units; chosen on validation
#: scenes, docs/design.md).
ROUTE_TOLERANCE = 0.5
#: The tie-break stands aside while a swarm-mate's closest approach is under the shield's
#: combined radius plus this, mm (chosen on validation swarms; docs/design.md).
ROUTE_CLEARANCE_MM = 6.0


def mover_seen(obs: NDArray[np.float32], movers: slice | None) -> NDArray[np.bool_]:
    """Per robot: whether a mover token of its observation (columns ``movers``) is present."""
    if movers is None:
        return np.zeros(len(obs), dtype=bool)
    return (obs[:, movers][:, MOVER_TOKEN - 1::MOVER_TOKEN] > 0.5).any(axis=1)


@dataclass(frozen=True)
class RouteTieBreak:
    """The filter (module docstring). Needs the decision's cost fields (a guided policy)."""

    tolerance: float
    name: str = "route tie-break"
    senses: SensorSuite = SWARM_SENSES

    def apply(self, decision: Decision) -> None:
        fields = decision.fields
        if fields is None:
            raise ValueError("route tie-break: the policy has no cost field (a guided "
                             "policy's observation has the guidance group)")
        p = decision.percept
        ends = decision.ends()
        cost, _ = fields.read(np.repeat(p.rows, ends.shape[1]), ends.reshape(-1, 3))
        routed = prefer_lowest(decision.prefs, cost.reshape(len(p.rows), -1), self.tolerance)
        calm = ~mover_seen(decision.obs, decision.layout.get("movers"))
        enc = encounters(decision)
        if enc is not None:
            close = enc.contact + ROBOT_MARGIN_MM + ROUTE_CLEARANCE_MM
            calm &= ~(enc.seen & (enc.miss < close)).any(axis=1)
        decision.prefs = np.where(calm[:, None], routed, decision.prefs)
