"""Anticipation: the later filters predict the robot's motion with the drift it measures, and
the shield keeps clear of what it senses moving.

Without it the tie-breaks and the shield predict a robot in still water among static
obstacles. With it (the guided and swarm navigators) every predicted step adds the flow the
robot measures where it is, and the shield also keeps clear of the movers its sensors see and,
in a swarm, of its sensed swarm-mates as spheres of the two bodies' combined radius plus
:data:`~nanonav.agents.filters.swarm.ROBOT_MARGIN_MM`, each going on at its velocity plus the
flow it measures where it is. The swarm-mates also lower the sensed clearance that decides
whom the shield checks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nanonav.agents.filters.decision import Decision
from nanonav.agents.filters.swarm import ROBOT_MARGIN_MM
from nanonav.world.conditions.movers import surface_distance
from nanonav.world.sensing import SensedBodies, SensorSuite

#: What anticipation predicts with.
SENSES = SensorSuite(drift=True, movers=True, robots=True, robot_drift=True)


@dataclass(frozen=True)
class Anticipation:
    """The filter (module docstring): it changes no preference, it sets what the later ones
    predict with (``decision.drift``, ``bodies`` and the lowered ``sensed``)."""

    name: str = "anticipation"
    senses: SensorSuite = SENSES

    def apply(self, decision: Decision) -> None:
        p = decision.percept
        decision.drift = p.drift
        movers = p.movers if p.movers is not None else SensedBodies.none(len(p.rows))
        if not p.in_swarm.any() or p.robots is None:
            decision.bodies = movers
            return
        others, drift = p.robots, p.robot_drift
        seen = others.radii > 0
        grown = SensedBodies(
            others.centers,
            np.where(seen, others.radii + p.robot_radius[:, None] + ROBOT_MARGIN_MM, 0.0),
            np.where(seen[..., None], others.velocity + drift, 0.0))
        decision.bodies = SensedBodies(*(np.concatenate([a, b], axis=1)
                                         for a, b in zip(movers, grown, strict=True)))
        if decision.sensed is not None and grown.radii.shape[1]:
            gap = surface_distance(p.position, grown.centers, grown.radii)
            decision.sensed = np.minimum(decision.sensed,
                                         np.where(grown.radii > 0, gap, np.inf).min(axis=1))
