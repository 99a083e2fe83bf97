"""The swarm summary: a swarm's outcomes condensed into the figures a swarm is judged by."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from nanonav.planners.api import Outcome
from nanonav.world.physics import PhysicsParams


def swarm_summary(outcomes: Sequence[Outcome], physics: PhysicsParams | None = None
                  ) -> dict[str, Any]:
    """The swarm's figures from its robots' outcomes (:func:`~nanonav.planners.flight.
    fly_swarm`): ``robots``; ``reached`` (robots at their goal) and ``all_reached``;
    ``robot_collisions``, the robots whose flight ended touching another robot;
    ``makespan_s``, the time the last robot's episode ended (s; the swarm's completion time
    when all reached); ``flown_mm``, the sum of the flown lengths."""
    params = physics if physics is not None else PhysicsParams()
    reached = sum(bool(o.execution.success) for o in outcomes)
    return {
        "robots": len(outcomes),
        "reached": reached,
        "all_reached": reached == len(outcomes),
        "robot_collisions": sum(o.plan.info.get("robot_contact") is not None for o in outcomes),
        "makespan_s": max((o.execution.steps for o in outcomes), default=0) * params.dt,
        "flown_mm": float(sum(o.execution.path_length_mm for o in outcomes)),
    }
