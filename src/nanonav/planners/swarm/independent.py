"""``independent``: every robot of a swarm plans its own path, and none knows about the others.

Each robot plans its own problem (its start and goal on the static map) with a geometric
planner, A* by default, and the path tracker flies it: the baseline every coordinated method
must beat (two robots swapping places on one line meet head-on).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from nanonav.planners.api import PlanResult
from nanonav.planners.registry import GEOMETRIC_KNOWLEDGE, NavigatorInfo, make_planner, registered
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
        self.knowledge = tuple(getattr(self.base, "knowledge", GEOMETRIC_KNOWLEDGE))
        self.tracker = getattr(self.base, "tracker", None)

    def plan(self, scene: Scene, *, seed: int | None = None,
             budget: float | None = None) -> PlanResult:
        """The base planner's plan of one robot's problem, under this navigator's name."""
        result = self.base.plan(scene, seed=seed, budget=budget)
        return replace(result, planner=self.name, info={**result.info, "base": self.base.name})


@registered(NavigatorInfo(
    "independent", "swarm", "independent", GEOMETRIC_KNOWLEDGE,
    "each robot its own A* plan, no coordination (the swarm baseline)", swarm=True))
def make_independent(**kwargs: Any) -> IndependentNavigator:
    return IndependentNavigator(**kwargs)
