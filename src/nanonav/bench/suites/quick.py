"""The ``quick`` suite: the paper's planners plus greedy, a few scenes on a few cells, for CI
and smoke runs. Its tables are the paper's (:mod:`nanonav.bench.suites.paper`)."""

from __future__ import annotations

from nanonav.bench.grid import Cell, PlannerEntry, Suite
from nanonav.bench.suites.lineups import classical, learned


def quick_suite() -> Suite:
    """A few scenes per cell: the paper's layout in seconds, for CI and smoke runs."""
    cells = (
        Cell("rect", "simple", 100.0),
        Cell("sphere", "medium", 100.0),
        Cell("mixed", "difficult", 100.0),
        Cell("mixed", "difficult", 50.0),
    )
    astar, rrt, apf = classical(rrt_iterations=400)
    dqn, idqn = learned()
    return Suite(
        name="quick",
        description="smoke run: a few scenes per cell",
        planners=(astar, rrt, dqn, idqn, apf, PlannerEntry("greedy")),
        cells=cells,
        episodes=3,
        tables=("kinds", "scales"),
        chunk=3,
    )
