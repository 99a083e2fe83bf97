"""D* Lite: its paths cost what A* rerun from scratch finds on the same sensed grid, before and
after repairs (with the robot moving between them), a repair expands far fewer nodes than that
rerun, and ``dstar`` flies ``local`` scenes it refuses at other levels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanonav.planners import make_planner, solve
from nanonav.planners.closed_loop.dstar import DStarLite, path_cost
from nanonav.planners.grid import grid_search
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.scenes import Scene
from nanonav.world.sensing import Sensing


def _astar(free: np.ndarray, start, goal) -> tuple[bool, float, int]:
    """A* from scratch (octile heuristic only) on the interior of ``free``."""
    found, expanded, nodes = grid_search(free[1:-1, 1:-1, 1:-1], tuple(np.subtract(start, 1)),
                                         tuple(np.subtract(goal, 1)), switch_after=-1)
    return found, (path_cost(nodes) if found else math.inf), expanded


def _random_grid(rng: np.random.Generator, n: int, density: float) -> np.ndarray:
    free = rng.random((n, n, n)) > density
    for axis in range(3):
        free[(slice(None),) * axis + (0,)] = False
        free[(slice(None),) * axis + (-1,)] = False
    return free


def _check(plan, free, start, goal) -> None:
    found, cost, _ = _astar(free, start, goal)
    assert plan.found == found
    if found:
        # D* Lite's costs are integers of 1e-9 mm, each move rounded up.
        assert plan.cost == pytest.approx(cost, abs=1e-9 * len(plan.nodes))
        assert path_cost(plan.nodes) == pytest.approx(cost, rel=1e-12, abs=1e-9)
        assert tuple(plan.nodes[0]) == tuple(start) and tuple(plan.nodes[-1]) == tuple(goal)
        assert np.all(free[tuple(plan.nodes.T)])
        assert np.abs(np.diff(plan.nodes, axis=0)).max() <= 1


@pytest.mark.parametrize("refresh_after", [20_000, 0, 7])
def test_dstar_equals_astar_from_scratch_on_random_sensed_grids(refresh_after: int) -> None:
    """Also with the map-aware heuristic switched in at once (0) or mid-search (7)."""
    rng = np.random.default_rng(12 + refresh_after)
    for _ in range(25):
        free = _random_grid(rng, int(rng.integers(6, 22)), float(rng.uniform(0.1, 0.4)))
        cells = np.argwhere(free)
        start, goal = (tuple(int(x) for x in cells[k]) for k in rng.integers(len(cells), size=2))
        search = DStarLite(free, goal, refresh_after=refresh_after)
        plan = search.plan(start)
        _check(plan, free, start, goal)
        for _ in range(4):  # the robot moves along its path, then senses new blocked cells
            if plan.found and len(plan.nodes) > 2:
                start = tuple(int(x) for x in plan.nodes[int(rng.integers(1, len(plan.nodes) - 1))])
            new = cells[rng.integers(len(cells), size=int(rng.integers(1, 30)))]
            new = new[~(np.all(new == start, axis=1) | np.all(new == goal, axis=1))]
            search.block(new)
            free[tuple(new.T)] = False
            plan = search.plan(start)
            _check(plan, free, start, goal)
        if refresh_after == 0:
            assert search.refreshes >= 1


@pytest.fixture(scope="module")
def maze() -> Scene:
    return generate(ScenarioSpec(size=50.0, kind="maze", difficulty="simple", seed=3))


def test_repairs_in_a_local_maze_flight_equal_astar_and_expand_far_fewer_nodes(
        maze: Scene, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every search of a real ``local`` flight, on the grid the robot has sensed by then, is
    checked against A* from scratch on that grid: the same cost, and the typical repair
    (the median over the flight) expands a small fraction of A*'s nodes."""
    log: list[tuple[int, int]] = []
    plan = DStarLite.plan

    def checked(self: DStarLite, start):
        out = plan(self, start)
        free = self.free.reshape(self.shape).astype(bool)
        goal = np.unravel_index(int(self.ints[2]), self.shape)
        found, cost, expanded = _astar(free, start, goal)
        assert out.found == found
        assert out.cost == pytest.approx(cost, abs=1e-9 * max(len(out.nodes), 1))
        log.append((out.expanded, expanded))
        return out

    monkeypatch.setattr(DStarLite, "plan", checked)
    flown = solve(make_planner("dstar"), maze, seed=0, sensing=Sensing("local"))
    assert flown.execution.reason == "goal"
    repairs = np.array(log[1:])  # the first search is not a repair
    assert len(repairs) >= 3
    assert np.median(repairs[:, 0]) < 0.25 * np.median(repairs[:, 1]), repairs.tolist()


def test_a_sealed_goal_is_not_found_and_blocking_is_idempotent() -> None:
    free = np.ones((9, 9, 9), dtype=bool)
    search = DStarLite(free, (4, 4, 4))
    assert search.plan((1, 1, 1)).found
    shell = np.argwhere(np.ones((3, 3, 3), dtype=bool)) + 3
    shell = shell[~np.all(shell == 4, axis=1)]
    assert search.block(shell) == 26
    assert search.block(shell) == 0
    plan = search.plan((1, 2, 1))
    assert not plan.found and math.isinf(plan.cost) and len(plan.nodes) == 0


def test_bad_grids_are_refused() -> None:
    with pytest.raises(ValueError, match="free"):
        DStarLite(np.ones((2, 5, 5), dtype=bool), (1, 1, 1))
    with pytest.raises(ValueError, match="goal"):
        DStarLite(np.zeros((5, 5, 5), dtype=bool), (2, 2, 2))
    with pytest.raises(ValueError, match="node"):
        DStarLite(np.ones((5, 5, 5), dtype=bool), (2, 2, 2)).plan((9, 0, 0))


def test_dstar_flies_a_local_maze_and_refuses_other_levels(maze: Scene) -> None:
    out = solve(make_planner("dstar"), maze, seed=0, sensing=Sensing("local"))
    assert out.execution.reason == "goal", out.execution.reason
    assert out.execution.min_clearance_mm > 1.0
    info = out.plan.info
    assert info["replans"] >= 2 and info["search_time_s"] > 0
    for level in ("map", "full"):
        refused = solve(make_planner("dstar"), maze, seed=0, sensing=Sensing(level))
        assert refused.plan.reason == "no_path"
        assert "dstar needs 'local'" in refused.plan.info["refused"]
