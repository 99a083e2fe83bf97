"""Swarm navigators and the swarm summary.

A swarm scene is flown by :func:`nanonav.planners.flight.fly_swarm`: one outcome per robot,
all robots in one simulator, touching one another when they meet. The navigators here say how
the robots plan:

* ``independent``: each robot plans its own A* path on the static map and the path tracker
  flies it; no robot knows about the others. The baseline every coordinated method must beat:
  two robots swapping places on one line meet head-on.

:func:`swarm_summary` condenses a swarm's outcomes into the figures a swarm is judged by.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from nanonav.planners.api import Outcome, PlanResult, make_planner, register_planner
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene


class IndependentNavigator:
    """Every robot its own plan from ``base`` (a geometric planner, A* by default), tracked
    without coordination. On a single-robot scene it is just ``base``."""

    name = "independent"
    closed_loop = False

    def __init__(self, base: str = "astar", **kwargs: Any) -> None:
        self.base = make_planner(base, **kwargs)
        if getattr(self.base, "closed_loop", False):
            raise ValueError(f"base: {base!r} is a closed-loop navigator; independent plans "
                             "with a geometric planner (astar, rrtstar, apf)")
        self.knowledge = tuple(getattr(self.base, "knowledge", ("full", "map")))
        self.tracker = getattr(self.base, "tracker", None)

    def plan(self, scene: Scene, *, seed: int | None = None,
             budget: float | None = None) -> PlanResult:
        """The base planner's plan of one robot's problem, under this navigator's name."""
        result = self.base.plan(scene, seed=seed, budget=budget)
        return replace(result, planner=self.name, info={**result.info, "base": self.base.name})


@register_planner("independent")
def _make_independent(**kwargs: Any) -> IndependentNavigator:
    return IndependentNavigator(**kwargs)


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
