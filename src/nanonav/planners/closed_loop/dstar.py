"""D* Lite on a 26-connected voxel grid, and ``dstar``: the navigator for ``local`` knowledge.

**The search** (:class:`DStarLite`; Koenig & Likhachev, "D* Lite", AAAI 2002). It searches
backwards, from the goal towards the robot, keeping for each node ``g`` (its cost to the goal
as last computed) and ``rhs`` (the one-step look-ahead ``min over successors of c + g``). A
node whose two differ is *inconsistent* and sits in a priority queue keyed
``[min(g, rhs) + h(start, node) + k_m, min(g, rhs)]``. ``compute`` expands the queue until the
robot's node is consistent and no queued key is below its own; its ``g`` is then the optimal
cost to the goal, and walking to the successor that minimises ``c + g`` traces an optimal path.
When cells become blocked, only the nodes next to them are re-examined, and the expansion that
follows repairs the costs that changed, so a wall sensed near the robot costs a few hundred
expansions, not a new search. When the robot moves, ``k_m`` grows by ``h(old, new)``, which
keeps every queued key a lower bound without re-keying the queue.

Costs are travel times ``length / ground speed``: without flow the ground speed is the drive's
``speed`` (1 for costs in mm, as A*'s); with a known flow field ``u`` (one vector per node, an
edge reads the mean of its two ends) the robot moving along the edge's unit direction ``d`` at
full drive has ground speed ``s = d.u + sqrt(speed^2 - |u|^2 + (d.u)^2)`` (Zermelo's problem on
a grid: the command is the ground velocity minus the drift), and an edge whose cross-flow is
stronger than the drive, or whose head-on flow is, is impassable. The heuristic is the octile
distance over the fastest possible ground speed, ``speed + max |u|``: admissible and consistent.
The search, the queue (an indexed binary heap with decrease-key and removal) and the repairs
are compiled with numba; each node costs two float64 and an index in the queue.

**The navigator** (:class:`DStarNavigator`, ``dstar``). At ``local`` knowledge it knows only
what its sensors have seen (the percept's known map, :mod:`nanonav.world.sensing`): unknown
cells are free,
the cells of each newly seen obstacle (inflated as A*'s grid, so every grid edge keeps
``d_safe``) are blocked, and D* Lite repairs the plan. It flies through
:class:`nanonav.planners.closed_loop.replanning.ReplanController`: a new path whenever
something new was seen, the robot strayed from its path, or every ``replan_every``
decisions.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanonav.planners.closed_loop.replanning import (
    GridPlan,
    ReplanConfig,
    ReplanController,
    SceneGrid,
)
from nanonav.planners.geometric.astar import AStarConfig
from nanonav.planners.grid import SCALE, heap_less, heap_sift_down, heap_sift_up, move_table
from nanonav.planners.registry import NavigatorInfo, registered
from nanonav.world.costfield import fill_field
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene
from nanonav.world.sensing import Sensing

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------- compiled search


# Costs are exact integers: lengths in units of 1 / SCALE mm (travel times in units of
# 1 / SCALE s per mm/s of speed; :func:`nanonav.planners.grid.move_table`), each move's cost
# rounded up. Keys that are equal in exact arithmetic are then equal in the machine too; with
# floats, rounding split ties between a node on the straight line to the robot and the robot's
# own key, and D* Lite stopped one expansion early.
#: "Unreachable" (g, rhs, an impassable edge); sums of it with any real cost stay below 2^63.
INF = np.int64(1) << np.int64(62)


@numba.njit(cache=True, inline="always")
def _cost(free, flow, u, q, offs, length, unit, speed):
    """Integer travel time of move ``q`` from node ``u`` (INF when an end is blocked, or the
    flow forbids the move or slows it below a thousandth of the drive); module docstring."""
    v = u + offs[q]
    if free[u] == 0 or free[v] == 0:
        return INF
    if flow.shape[0] == 0:
        s = speed
    else:
        fx = 0.5 * (flow[u, 0] + flow[v, 0])
        fy = 0.5 * (flow[u, 1] + flow[v, 1])
        fz = 0.5 * (flow[u, 2] + flow[v, 2])
        along = fx * unit[q, 0] + fy * unit[q, 1] + fz * unit[q, 2]
        disc = speed * speed - (fx * fx + fy * fy + fz * fz) + along * along
        if disc < 0.0:
            return INF
        s = along + math.sqrt(disc)
        if s <= 1e-3 * speed:
            return INF
    if s == 1.0:
        return length[q]
    return np.int64(math.ceil(length[q] / s))


@numba.njit(cache=True)
def _heap_remove(hk1, hk2, hn, hpos, i, size):
    """Remove entry ``i``; the new size."""
    hpos[hn[i]] = -1
    size -= 1
    if i != size:
        hk1[i], hk2[i], hn[i] = hk1[size], hk2[size], hn[size]
        hpos[hn[i]] = i
        w = hn[i]
        heap_sift_up(hk1, hk2, hn, hpos, i)
        heap_sift_down(hk1, hk2, hn, hpos, hpos[w], size)
    return size


# ints: [heap size, start, goal, ny, nz, k_m, field unit]; reals: [speed, heuristic scale]
_SIZE, _START, _GOAL, _NY, _NZ, _KM, _FUNIT = 0, 1, 2, 3, 4, 5, 6
_SPEED, _HSCALE = 0, 1


@numba.njit(cache=True)
def _h(a, b, ints, reals, length, field):
    """The heuristic: the integer octile distance (exact 26-connected length in free space
    under the integer move lengths) over the fastest ground speed, rounded down, so that
    ``h(a) <= c(a, b) + h(b)`` holds exactly."""
    ny, nz = ints[_NY], ints[_NZ]
    sx = ny * nz
    x = abs(a // sx - b // sx)
    y = abs((a // nz) % ny - (b // nz) % ny)
    z = abs(a % nz - b % nz)
    lo = min(x, min(y, z))
    hi = max(x, max(y, z))
    mid = x + y + z - lo - hi
    # Move 0 is (-1, -1, -1), move 1 (-1, -1, 0), move 4 (-1, 0, 0).
    d = length[0] * lo + length[1] * (mid - lo) + length[4] * (hi - mid)
    if field.shape[0] > 0 and field[a] >= 0 and field[b] >= 0:  # the map-aware bound
        d = max(d, (field[b] - field[a]) * ints[_FUNIT])
    if reals[_HSCALE] == 1.0:
        return d
    return np.int64(math.floor(d * reals[_HSCALE]))


@numba.njit(cache=True)
def _requeue(u, g, rhs, hk1, hk2, hn, hpos, ints, reals, length, field):
    """Queue ``u`` at its key if it is inconsistent, else take it out of the queue."""
    i = hpos[u]
    if g[u] != rhs[u]:
        k2 = min(g[u], rhs[u])
        k1 = k2 + _h(ints[_START], u, ints, reals, length, field) + ints[_KM]
        if i >= 0:
            hk1[i], hk2[i] = k1, k2
            heap_sift_up(hk1, hk2, hn, hpos, i)
            heap_sift_down(hk1, hk2, hn, hpos, hpos[u], ints[_SIZE])
        else:
            s = ints[_SIZE]
            hk1[s], hk2[s], hn[s] = k1, k2, u
            ints[_SIZE] = s + 1
            heap_sift_up(hk1, hk2, hn, hpos, s)
    elif i >= 0:
        ints[_SIZE] = _heap_remove(hk1, hk2, hn, hpos, i, ints[_SIZE])


@numba.njit(cache=True)
def _update_vertex(u, free, flow, g, rhs, hk1, hk2, hn, hpos, ints, reals, offs, length, unit,
                   field):
    """D* Lite's UpdateVertex: ``rhs(u)`` from all 26 successors, then requeue."""
    if u != ints[_GOAL]:
        best = INF
        if free[u]:
            for q in range(26):
                c = _cost(free, flow, u, q, offs, length, unit, reals[_SPEED])
                if c < INF:
                    val = c + g[u + offs[q]]
                    if val < best:
                        best = val
        rhs[u] = best
    _requeue(u, g, rhs, hk1, hk2, hn, hpos, ints, reals, length, field)


@numba.njit(cache=True)
def _compute(free, flow, g, rhs, hk1, hk2, hn, hpos, ints, reals, offs, length, unit, field,
             limit):
    """D* Lite's ComputeShortestPath (with the usual refinement: a node whose ``g`` falls
    offers its predecessors ``c + g`` directly, and only the predecessors whose ``rhs`` came
    through a node whose ``g`` rose are rescanned). Stops after ``limit`` expansions if
    ``limit`` >= 0; returns (expansions, whether it finished)."""
    start, goal, speed = ints[_START], ints[_GOAL], reals[_SPEED]
    expanded = 0
    while ints[_SIZE] > 0:
        s2 = min(g[start], rhs[start])
        s1 = s2 + ints[_KM]  # h(start, start) = 0
        if not heap_less(hk1[0], hk2[0], hn[0], s1, s2, -1) and rhs[start] == g[start]:
            break
        if expanded == limit:
            return expanded, False
        u = hn[0]
        k1_old, k2_old = hk1[0], hk2[0]
        k2 = min(g[u], rhs[u])
        k1 = k2 + _h(start, u, ints, reals, length, field) + ints[_KM]
        expanded += 1
        if heap_less(k1_old, k2_old, u, k1, k2, u):  # stale key: re-queue at the true one
            hk1[0], hk2[0] = k1, k2
            heap_sift_down(hk1, hk2, hn, hpos, 0, ints[_SIZE])
            continue
        ints[_SIZE] = _heap_remove(hk1, hk2, hn, hpos, 0, ints[_SIZE])
        if g[u] > rhs[u]:  # overconsistent: settle, offer predecessors the new cost
            gu = rhs[u]
            g[u] = gu
            for q in range(26):
                v = u + offs[q]
                if free[v] and v != goal:
                    c = _cost(free, flow, v, 25 - q, offs, length, unit, speed)
                    if c < INF and c + gu < rhs[v]:
                        rhs[v] = c + gu
                        _requeue(v, g, rhs, hk1, hk2, hn, hpos, ints, reals, length, field)
        else:  # underconsistent: raise, rescan whoever relied on the old cost
            g_old = g[u]
            g[u] = INF
            _update_vertex(u, free, flow, g, rhs, hk1, hk2, hn, hpos, ints, reals, offs,
                           length, unit, field)
            for q in range(26):
                v = u + offs[q]
                if free[v] and v != goal:
                    c = _cost(free, flow, v, 25 - q, offs, length, unit, speed)
                    if c < INF and c + g_old == rhs[v]:
                        _update_vertex(v, free, flow, g, rhs, hk1, hk2, hn, hpos, ints,
                                       reals, offs, length, unit, field)
    return expanded, True


@numba.njit(cache=True)
def _rekey(g, rhs, hk1, hk2, hn, hpos, ints, reals, length, field):
    """Every queued key afresh (after a new heuristic or a reset ``k_m``), then re-heapify.
    ``g`` and ``rhs`` do not depend on the heuristic, so the search carries on from here."""
    size = ints[_SIZE]
    start = ints[_START]
    for i in range(size):
        u = hn[i]
        hk2[i] = min(g[u], rhs[u])
        hk1[i] = hk2[i] + _h(start, u, ints, reals, length, field) + ints[_KM]
    for i in range(size // 2 - 1, -1, -1):
        heap_sift_down(hk1, hk2, hn, hpos, i, size)


@numba.njit(cache=True)
def _block(cells, free, flow, g, rhs, hk1, hk2, hn, hpos, ints, reals, offs, length, unit,
           field):
    """Block ``cells`` (flat, interior) and re-examine them and their neighbours. A cell the
    search never reached (``g`` and ``rhs`` infinite) changes nobody's costs: only marked."""
    for c in cells:
        free[c] = 0
    for c in cells:
        if g[c] < INF or rhs[c] < INF or hpos[c] >= 0:
            _update_vertex(c, free, flow, g, rhs, hk1, hk2, hn, hpos, ints, reals, offs,
                           length, unit, field)
        if g[c] == INF:
            continue  # no neighbour's rhs came through it
        for q in range(26):
            v = c + offs[q]
            if free[v]:
                _update_vertex(v, free, flow, g, rhs, hk1, hk2, hn, hpos, ints, reals, offs,
                               length, unit, field)


@numba.njit(cache=True)
def _extract(free, flow, g, start, goal, speed, offs, length, unit):
    """Flat nodes from ``start`` to ``goal`` following the cheapest ``c + g`` (empty: none).
    Every step lowers ``g`` strictly (costs are positive integers), so it cannot cycle."""
    out = np.empty(64, np.int64)
    out[0] = start
    m = 1
    u = start
    while u != goal:
        best, bq = INF, -1
        for q in range(26):
            c = _cost(free, flow, u, q, offs, length, unit, speed)
            if c < INF:
                val = c + g[u + offs[q]]
                if val < best:
                    best, bq = val, q
        if bq < 0 or g[u + offs[bq]] >= g[u]:
            return out[:0]
        u = u + offs[bq]
        if m == len(out):
            grown = np.empty(2 * m, np.int64)
            grown[:m] = out
            out = grown
        out[m] = u
        m += 1
    return out[:m]


# ------------------------------------------------------------------------ the search


class DStarLite:
    """Incremental shortest paths to a fixed goal on a 26-connected grid (module docstring).

    Args:
        free: ``(nx, ny, nz)`` bool, the nodes the robot may occupy (the outer layer is
            treated as blocked whatever it holds).
        goal: the goal node ``(i, j, k)``.
        resolution: node spacing, mm.
        speed: the drive's speed (mm/s) that turns lengths into travel times (1: costs in mm).
        flow: ``(nx, ny, nz, 3)`` flow velocity at each node, mm/s (None: still fluid).
        refresh_after: expansions of one search after which it switches to the map-aware
            heuristic (:meth:`_refresh`; still fluid only; < 0: never). A repair in a maze,
            where a newly seen wall raises the costs of much of what was searched, then costs
            one flood instead of long re-expansions.
    """

    def __init__(self, free: ArrayLike, goal: Sequence[int], resolution: float = 1.0, *,
                 speed: float = 1.0, flow: ArrayLike | None = None,
                 refresh_after: int = 5_000) -> None:
        grid = np.array(free, dtype=np.uint8)
        if grid.ndim != 3 or min(grid.shape) < 3:
            raise ValueError(f"free: must be a 3D grid at least 3 nodes a side, got {grid.shape}")
        if not (math.isfinite(resolution) and resolution > 0 and math.isfinite(speed)
                and speed > 0):
            raise ValueError("resolution, speed: must be finite numbers > 0")
        for axis in range(3):
            grid[(slice(None),) * axis + (0,)] = 0
            grid[(slice(None),) * axis + (-1,)] = 0
        self.shape = grid.shape
        self.resolution = float(resolution)
        n = grid.size
        self.free = grid.ravel()
        if flow is None:
            self.flow = np.zeros((0, 3))
            umax = 0.0
        else:
            self.flow = np.ascontiguousarray(np.asarray(flow, dtype=np.float64).reshape(n, 3))
            umax = float(np.sqrt((self.flow**2).sum(axis=1)).max()) if n else 0.0
        self.speed = float(speed)
        self.g = np.full(n, INF, np.int64)
        self.rhs = np.full(n, INF, np.int64)
        self.hk1 = np.empty(n, np.int64)
        self.hk2 = np.empty(n, np.int64)
        self.hn = np.empty(n, np.int64)
        self.hpos = np.full(n, -1, np.int32)
        self.offs, self.length, self.unit = move_table(grid.shape[1] * grid.shape[2],
                                                       grid.shape[2], self.resolution)
        g_flat = self._flat(goal)
        if not self.free[g_flat]:
            raise ValueError(f"goal: node {tuple(goal)} is blocked")
        # A*'s flood (costfield.fill_field) counts a grid step as at most 999, 1414, 1732
        # thousandths: times res * 1e6 that never exceeds the integer move lengths.
        funit = math.floor(1e6 * self.resolution)
        self.ints = np.array([0, g_flat, g_flat, grid.shape[1], grid.shape[2], 0, funit],
                             np.int64)
        self.field = np.zeros(0, np.int64)
        self.refresh_after = refresh_after if flow is None else -1
        self.refreshes = 0
        self.reals = np.array([self.speed, 1.0 / (self.speed + umax)])
        self.rhs[g_flat] = 0
        self.hk1[0], self.hk2[0], self.hn[0] = 0, 0, g_flat  # a lower bound: re-keyed on pop
        self.hpos[g_flat] = 0
        self.ints[_SIZE] = 1
        self._moved = False  # no compute yet: the first start needs no k_m

    def _flat(self, node: Sequence[int]) -> int:
        idx = tuple(int(x) for x in node)
        if len(idx) != 3 or not all(0 <= a < s for a, s in zip(idx, self.shape, strict=True)):
            raise ValueError(f"node: {node!r} is not a node of a {self.shape} grid")
        return int(np.ravel_multi_index(idx, self.shape))

    def _state(self) -> tuple[Any, ...]:
        return (self.free, self.flow, self.g, self.rhs, self.hk1, self.hk2, self.hn, self.hpos,
                self.ints, self.reals, self.offs, self.length, self.unit, self.field)

    def _move_start(self, start: int) -> None:
        old = int(self.ints[_START])
        if start != old:
            if self._moved:  # keys queued for the old start stay lower bounds
                self.ints[_KM] += _h(old, start, self.ints, self.reals, self.length, self.field)
            self.ints[_START] = start
        self._moved = True

    def _refresh(self, start: int) -> None:
        """Make the heuristic ``max(octile, F(node) - F(start))``, F the distance from the
        robot's node over the grid as it is now (A*'s Dial flood, stopped once the goal is
        settled). Cells only ever become blocked, so F stays a lower bound as the grid fills in
        and the robot moves (its differences obey the triangle inequality ``k_m`` relies on).
        The queue is re-keyed with ``k_m`` = 0; ``g`` and ``rhs`` stand."""
        field = np.empty(self.free.size, np.int64)
        fill_field(self.free.view(np.bool_).reshape(self.shape), start, field,
                    int(self.ints[_GOAL]))
        self.field = field
        self.ints[_KM] = 0
        _rekey(self.g, self.rhs, self.hk1, self.hk2, self.hn, self.hpos, self.ints, self.reals,
               self.length, self.field)
        self.refreshes += 1

    def is_free(self, node: Sequence[int]) -> bool:
        return bool(self.free[self._flat(node)])

    def block(self, cells: ArrayLike) -> int:
        """Mark node indices ``cells`` (``(k, 3)``) blocked and queue what that changes (the
        next :meth:`plan` repairs it). Returns how many were free before."""
        idx = np.asarray(cells, dtype=np.int64).reshape(-1, 3)
        if len(idx) == 0:
            return 0
        hi = np.array(self.shape) - 1
        idx = idx[np.all((idx >= 1) & (idx < hi), axis=1)]  # the outer layer is blocked already
        flat = np.ravel_multi_index(tuple(idx.T), self.shape).astype(np.int64)
        flat = np.unique(flat[self.free[flat] != 0])
        if len(flat):
            _block(flat, *self._state())
        return len(flat)

    def plan(self, start: Sequence[int]) -> GridPlan:
        """The optimal path from node ``start`` to the goal on the grid as it is now."""
        s = self._flat(start)
        self._move_start(s)
        expanded, done = _compute(*self._state(), self.refresh_after)
        if not done:  # a big repair: a heuristic that knows the walls, then carry on
            self._refresh(s)
            more, _ = _compute(*self._state(), -1)
            expanded += more
        expanded = int(expanded)
        if not (self.free[s] and self.g[s] < INF):
            return GridPlan(False, math.inf, np.zeros((0, 3), np.int64), expanded)
        flat = _extract(self.free, self.flow, self.g, s, int(self.ints[_GOAL]), self.speed,
                        self.offs, self.length, self.unit)
        if len(flat) == 0:
            return GridPlan(False, math.inf, np.zeros((0, 3), np.int64), expanded)
        nodes = np.stack(np.unravel_index(flat, self.shape), axis=-1).astype(np.int64)
        return GridPlan(True, float(self.g[s]) / SCALE, nodes, expanded)


def path_cost(nodes: ArrayLike, resolution: float = 1.0) -> float:
    """Length (mm) of a node path on a grid of spacing ``resolution``."""
    d = np.diff(np.asarray(nodes, dtype=np.float64), axis=0)
    return float(resolution * np.sqrt((d**2).sum(axis=1)).sum())


# ---------------------------------------------------------------------- the navigator


class IncrementalGrid(SceneGrid):
    """A :class:`~nanonav.planners.closed_loop.replanning.SceneGrid` whose searches are one D* Lite
    (``search``; None while there is no goal node)."""

    search: DStarLite | None = None

    def plan_nodes(self, node: tuple[int, int, int]) -> GridPlan:
        if self.search is None:
            return GridPlan(False, math.inf, np.zeros((0, 3), np.int64), 0)
        return self.search.plan(node)


class _SensedGrid(IncrementalGrid):
    """The grid of what a ``local`` view has seen so far, searched by D* Lite."""

    def __init__(self, known: Scene, cfg: AStarConfig, config: ReplanConfig) -> None:
        super().__init__(known, cfg, config)
        self.repairs = 0
        self.search = self._new_search()

    def _new_search(self) -> DStarLite | None:
        if self.goal_node is None:
            return None
        return DStarLite(~self.grid.blocked, self.goal_node, self.resolution)

    def update(self, known: Scene) -> bool:
        """Take in ``known``, the obstacles the sensors have seen so far; True when something
        new appeared (its cells are blocked and queued for D* Lite's repair)."""
        seen = known
        if seen is self.scene:
            return False
        cells = self.add_obstacles(seen)
        tic = time.perf_counter()
        if self.search is not None:
            self.search.block(cells)
        if self.search is None or not self.search.is_free(self.goal_node):
            # The goal's node was walled in: a new goal node, a new search.
            self.goal_node = self.node(self.goal)
            self.search = self._new_search()
        self.search_time_s += time.perf_counter() - tic
        self.repairs += 1
        return True


@dataclass
class DStarNavigator:
    """``dstar``: D* Lite on the sensed grid, flown by the replanning tracker (``local`` only:
    with the map known in advance there is nothing to repair, ``replan`` is the navigator)."""

    config: ReplanConfig
    astar: AStarConfig
    name: str = "dstar"
    closed_loop: bool = True
    knowledge: tuple[str, ...] = ("local",)

    def controller(self, known: Sequence[Scene], *, physics: PhysicsParams,
                   sensing: Sensing) -> ReplanController:
        grids = [partial(_SensedGrid, sc, self.astar, self.config) for sc in known]
        return ReplanController(grids, known, physics, self.config)


@registered(NavigatorInfo(
    "dstar", "closed-loop", "D* Lite", DStarNavigator.knowledge,
    "D* Lite on the sensed grid, repaired as obstacles come into view"))
def make_dstar(*, resolution: float = 1.0, replan_every: int = 20, tolerance_mm: float = 1.0,
               compensate_flow: bool = True) -> DStarNavigator:
    """Registry factory: ``make_planner("dstar", resolution=1.0)`` (grid spacing, mm; the
    replanning settings as in :class:`~nanonav.planners.closed_loop.replanning.ReplanConfig`)."""
    return DStarNavigator(ReplanConfig(replan_every=replan_every, tolerance_mm=tolerance_mm,
                                       compensate_flow=compensate_flow),
                          AStarConfig(resolution=resolution))


def warm_up() -> None:
    """Load (or compile) the D* Lite kernels once, outside any timing."""
    free = np.ones((5, 5, 5), dtype=bool)
    s = DStarLite(free, (3, 3, 3))
    s.plan((1, 1, 1))
    s.block([(2, 2, 2)])
    s.plan((1, 2, 1))
