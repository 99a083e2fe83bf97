"""Navigators: one interface (:mod:`nanonav.planners.api`), the one flight loop
(:mod:`nanonav.planners.flight`), the path tracker (:mod:`nanonav.planners.tracker`), path
helpers (:mod:`nanonav.planners.paths`), the grid-search toolkit (:mod:`nanonav.planners.grid`)
and the classical navigators, by family: :mod:`nanonav.planners.geometric` (A*, RRT*, APF),
:mod:`nanonav.planners.closed_loop` (greedy, replan, D* Lite, SIPP and the replanning machinery
they share) and :mod:`nanonav.planners.swarm` (independent, prioritized, ORCA, the swarm
summary).

Importing this package registers every classical navigator. The learned ones are registered
lazily: their module (and torch) is imported on the first ``make_planner`` of their names,
never by naming a classical one.
"""

from __future__ import annotations

import importlib

from nanonav.planners.api import (
    KNOWLEDGE,
    REASONS,
    ClosedLoopNavigator,
    Controller,
    Execution,
    Outcome,
    Planner,
    PlanResult,
    available_planners,
    make_planner,
    register_lazy,
    register_planner,
)
from nanonav.planners.flight import fly, fly_swarm, solve
from nanonav.planners.paths import count_waypoints, merge_collinear
from nanonav.world.geometry import path_length

# Classical navigator modules register themselves on import.
for _name in ("geometric.astar", "geometric.rrt_star", "geometric.apf", "closed_loop.greedy",
              "closed_loop.dstar", "closed_loop.replan", "closed_loop.sipp",
              "swarm.independent", "swarm.prioritized", "swarm.orca"):
    importlib.import_module(f"nanonav.planners.{_name}")

#: Learned navigators: registered by their module when first asked for.
LEARNED = {name: "nanonav.agents.planner"
           for name in ("dqn", "idqn", "dqn-paper", "idqn-paper", "gidqn", "gdqn", "sgidqn")}
for _name, _module in LEARNED.items():
    register_lazy(_name, _module)


def warm_up() -> None:
    """Load the compiled kernels (simulator, clearance, A*, RRT*) once, outside any timing."""
    from nanonav.planners.flight import warm_up as _flight_warm_up
    from nanonav.planners.geometric.astar import warm_up as _astar_warm_up
    from nanonav.planners.geometric.rrt_star import warm_up as _rrt_warm_up

    _flight_warm_up()
    _astar_warm_up()
    _rrt_warm_up()


__all__ = [
    "KNOWLEDGE",
    "REASONS",
    "ClosedLoopNavigator",
    "Controller",
    "Execution",
    "Outcome",
    "PlanResult",
    "Planner",
    "available_planners",
    "count_waypoints",
    "fly",
    "fly_swarm",
    "make_planner",
    "merge_collinear",
    "path_length",
    "register_lazy",
    "register_planner",
    "solve",
    "warm_up",
]
