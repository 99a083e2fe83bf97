"""Shared fixtures of the benchmark tests: a tiny straight-line planner and a tiny suite."""

from __future__ import annotations

import time

import numpy as np
import pytest

from nanonav.bench.suites import Cell, PlannerEntry, Suite
from nanonav.planners.api import PlanResult
from nanonav.planners.registry import NavigatorInfo, register, unregister


class StraightPlanner:
    """Plans the straight segment start -> goal (it collides whenever that segment is blocked)."""

    name = "straight"
    closed_loop = False
    knowledge = ("full", "map")

    def plan(self, scene, *, seed=None, budget=None):
        t0 = time.perf_counter()
        path = np.stack([scene.start_array, scene.goal_array])
        return PlanResult(self.name, True, "goal", path, time.perf_counter() - t0, 2, 2, {})


@pytest.fixture(scope="module", autouse=True)
def straight_registered():
    """The straight planner is in the registry while a bench test module runs, and only then
    (other test files in the same worker must not see it, e.g. in ``--planner all``)."""
    info = NavigatorInfo("straight", "geometric", "straight", StraightPlanner.knowledge,
                         "the straight segment from start to goal (a test planner)")
    register(info, lambda **kw: StraightPlanner())
    try:
        yield
    finally:
        unregister("straight")


@pytest.fixture
def tiny_suite() -> Suite:
    """Two cells (mixed difficult at 50 and 100 mm), the straight planner, one missing planner."""
    return Suite(
        name="tiny",
        description="test suite",
        planners=(PlannerEntry("straight"), PlannerEntry("no_such_planner")),
        cells=(Cell("mixed", "difficult", 50.0), Cell("mixed", "difficult", 100.0),
               Cell("no_such_kind", "simple", 100.0)),
        episodes=3,
        chunk=2,
        tables=("kinds", "scales"),
    )
