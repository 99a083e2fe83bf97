"""A* on a 26-connected voxel grid, then exact line-of-sight shortcutting.

The grid (:func:`nanonav.world.geometry.occupancy_grid`) blocks every node closer than
``r_grid = sqrt(d_safe^2 + 3 res^2 / 4)`` to an obstacle or a wall. That inflation is what makes
grid edges safe in the continuous scene: an edge is at most ``sqrt(3) res`` long, so if both
ends are at least ``r_grid`` from every point of an obstacle, every point of the edge is at
least ``sqrt(r_grid^2 - 3 res^2 / 4) = d_safe`` from it. The raw grid path therefore already has
clearance ``d_safe``; the line-of-sight shortcut and corner-cutting passes
(:func:`~nanonav.planners.base.smooth_path`) only ever add segments that pass the exact
continuous test, and the final polyline is verified once more (by the world's own
:func:`~nanonav.world.geometry.path_clearance`) before it is returned.

The search itself is compiled with numba (a heapq A* in Python costs 10-15 us per node, seconds
for a flood of a 101^3 grid): a binary heap ordered by (f, h, node index), so ties are broken
deterministically towards the goal, and the exact octile-3D heuristic
``sqrt(3) d1 + sqrt(2) (d2 - d1) + (d3 - d2)`` over the sorted axis offsets ``d1 <= d2 <= d3``,
which is the true 26-connected distance in free space (admissible and consistent), so A*
returns the optimal grid path. A flood from the goal runs alongside, so a goal sealed off from
the start is reported as ``no_path`` after exploring only the smaller of the two regions.

Behind walls (mazes, porous media) the octile distance is blind and A* floods most of the grid
(about 380k of 590k nodes on a 100 mm maze at 1 mm). So after ``switch_after`` expansions the
search carries on with ``max(octile, goal field)``: the cost to go under integer edge weights
just below the true ones, computed by one Dial's-algorithm flood from the goal (bucket lists,
no heap: 60-85 ns per node against 750 for A*) that stops once it has settled the start. It is
a shortest-path distance over cheaper edges, so it is admissible and consistent, within 0.1 %
of the true cost to go, and A* then expands little more than the path; the grid optimum is
unchanged (the particular optimal path that ties pick may differ).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from nanonav.planners.api import PlanResult
from nanonav.planners.paths import ClearanceChecker, count_waypoints, smooth_path
from nanonav.planners.registry import GEOMETRIC_KNOWLEDGE, NavigatorInfo, registered
from nanonav.world.costfield import W_SCALE as _W_SCALE
from nanonav.world.costfield import fill_field as _fill_field
from nanonav.world.geometry import OccupancyGrid, occupancy_grid, path_length
from nanonav.world.physics import D_SAFE
from nanonav.world.scenes import Scene

SQRT2 = math.sqrt(2.0)
SQRT3 = math.sqrt(3.0)


#: The 26 grid moves (di, dj, dk), each axis in {-1, 0, 1}, in lexicographic order (move
#: ``25 - q`` is the reverse of move ``q``): the one table every grid search here uses.
MOVES = np.array([(di, dj, dk) for di in (-1, 0, 1) for dj in (-1, 0, 1) for dk in (-1, 0, 1)
                  if (di, dj, dk) != (0, 0, 0)], dtype=np.int64)


@dataclass(frozen=True)
class AStarConfig:
    """Settings of the grid A* planner.

    Attributes:
        resolution: voxel size, mm (coarsened automatically only when the grid would exceed
            ``max_nodes``; the resolution used is reported in ``info``).
        d_safe: clearance the final path keeps from obstacles and walls, mm.
        max_nodes: largest grid, in nodes (about 24 bytes of memory each while searching).
        smooth: shortcut and corner-cut the grid path (off: the raw grid path).
        smooth_rounds: rounds of corner cutting after the first shortcut.
        switch_after: expansions of plain octile A* after which the search is taken to be
            flooding (a goal behind walls) and carries on with ``max(octile, goal field)``,
            a lower bound on the cost to go that sees walls (one Dial flood from the goal,
            then far fewer expansions; still optimal). A search that ends sooner pays
            nothing extra. None (default): a tenth of the free nodes, about what the flood
            costs in A* expansions (60-85 ns per node against 750), so a search is never
            more than about twice as slow as octile A* alone, whatever the scene (the
            ski-rental rule). < 0: never switch.
    """

    resolution: float = 1.0
    d_safe: float = D_SAFE
    max_nodes: int = 1 << 24
    smooth: bool = True
    smooth_rounds: int = 8
    switch_after: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(f"resolution: must be a positive number of mm, got {self.resolution}")
        if not (math.isfinite(self.d_safe) and self.d_safe >= 0):
            raise ValueError(f"d_safe: must be >= 0 mm, got {self.d_safe}")
        if self.max_nodes < 8:
            raise ValueError(f"max_nodes: must be >= 8, got {self.max_nodes}")

    def grid_inflation(self, resolution: float) -> float:
        """Node inflation that keeps every 26-connected grid edge ``d_safe`` clear."""
        return math.sqrt(self.d_safe**2 + 0.75 * resolution**2)


# ------------------------------------------------------------------ compiled search


@numba.njit(cache=True, inline="always")
def _less(fa: float, ha: float, na: int, fb: float, hb: float, nb: int) -> bool:
    if fa != fb:
        return fa < fb
    if ha != hb:
        return ha < hb
    return na < nb


@numba.njit(cache=True)
def _octile(i: int, j: int, k: int, gi: int, gj: int, gk: int, res: float) -> float:
    a = abs(i - gi)
    b = abs(j - gj)
    c = abs(k - gk)
    lo = min(a, min(b, c))
    hi = max(a, max(b, c))
    mid = a + b + c - lo - hi
    return res * (1.7320508075688772 * lo + 1.4142135623730951 * (mid - lo) + (hi - mid))


@numba.njit(cache=True)
def _grow(a, used):
    """A copy of ``a`` with twice the capacity (the first ``used`` entries kept)."""
    b = np.empty(2 * len(a), a.dtype)
    b[:used] = a[:used]
    return b


@numba.njit(cache=True, inline="always")
def _sift_up(hf, hh, hn, slot, pos):
    """Move heap entry ``pos`` up to its place, keeping ``slot[node]`` = its heap index."""
    fv, hv, v = hf[pos], hh[pos], hn[pos]
    while pos > 0:
        par = (pos - 1) >> 1
        if not _less(fv, hv, v, hf[par], hh[par], hn[par]):
            break
        hf[pos], hh[pos], hn[pos] = hf[par], hh[par], hn[par]
        slot[hn[pos]] = pos
        pos = par
    hf[pos], hh[pos], hn[pos] = fv, hv, v
    slot[v] = pos


@numba.njit(cache=True, inline="always")
def _sift_down(hf, hh, hn, slot, pos, size):
    """Move heap entry ``pos`` down to its place in a heap of ``size`` entries, keeping
    ``slot[node]`` = its heap index (D* Lite uses it too, :mod:`nanonav.planners.dstar`)."""
    fv, hv, v = hf[pos], hh[pos], hn[pos]
    while True:
        c = 2 * pos + 1
        if c >= size:
            break
        if c + 1 < size and _less(hf[c + 1], hh[c + 1], hn[c + 1], hf[c], hh[c], hn[c]):
            c += 1
        if not _less(hf[c], hh[c], hn[c], fv, hv, v):
            break
        hf[pos], hh[pos], hn[pos] = hf[c], hh[c], hn[c]
        slot[hn[pos]] = pos
        pos = c
    hf[pos], hh[pos], hn[pos] = fv, hv, v
    slot[v] = pos


@numba.njit(cache=True, inline="always")
def _pop(hf, hh, hn, slot, size):
    """Remove the heap's top entry (``size`` entries before); the new size."""
    size -= 1
    if size > 0:
        hf[0], hh[0], hn[0] = hf[size], hh[size], hn[size]
        _sift_down(hf, hh, hn, slot, 0, size)
    return size


_NEW = -1  # slot values: never reached
_SHUT = -2  # closed (expanded) or blocked


@numba.njit(cache=True)
def _search(free, start, goal, res, field, limit):  # noqa: C901  (one tight loop in one piece)
    """A* over the free nodes of a 3D grid whose outer layer is blocked (no bounds checks).

    ``free`` is a C-ordered 3D bool array; ``start``/``goal`` are flat indices. The open set is
    an indexed binary heap (one entry per node, decrease-key in place). The heuristic is the
    octile distance, then ``max(octile, res * field / _W_SCALE)`` once ``limit`` >= 0
    expansions have passed
    (``field``, a buffer of one int64 per node, is then filled by :func:`_fill_field` and the
    open set re-keyed: every closed node already has its optimal cost, since both heuristics
    are consistent, so carrying on stays optimal). Until then a breadth-first flood from the
    goal runs alongside, one node per eight A* expansions, until the two meet: if the flood
    runs dry first, the goal is sealed off and the search stops early instead of flooding
    everything the start can reach. Returns (found, expanded, whether the field was used, path
    as flat indices from start to goal).
    """
    nx, ny, nz = free.shape
    n = nx * ny * nz
    flat = free.ravel()
    sy = nz
    sx = ny * nz
    offs = np.empty(26, np.int64)
    cost = np.empty(26, np.float64)
    odi = np.empty(26, np.int64)
    odj = np.empty(26, np.int64)
    odk = np.empty(26, np.int64)
    for m in range(26):
        di, dj, dk = MOVES[m, 0], MOVES[m, 1], MOVES[m, 2]
        offs[m] = di * sx + dj * sy + dk
        odi[m], odj[m], odk[m] = di, dj, dk
        s = abs(di) + abs(dj) + abs(dk)
        cost[m] = res * (1.0 if s == 1 else (1.4142135623730951 if s == 2 else
                                             1.7320508075688772))
    # slot[v]: heap index of an open node, _NEW, or _SHUT (one array read per neighbour).
    slot = np.empty(n, np.int32)
    for t in range(n):
        slot[t] = _NEW if flat[t] else _SHUT
    g = np.empty(n, np.float64)  # valid once a node was reached
    parent = np.empty(n, np.int8)
    seen = np.zeros(n, np.uint8)  # reached by the goal-side flood
    gi, gj, gk = goal // sx, (goal // sy) % ny, goal % nz
    hf = np.empty(4096, np.float64)
    hh = np.empty(4096, np.float64)
    hn = np.empty(4096, np.int64)
    queue = np.empty(4096, np.int64)
    queue[0] = goal
    q_head, q_tail = 0, 1
    seen[goal] = 1
    use_field = False
    flooding = start != goal
    g[start] = 0.0
    h0 = _octile(start // sx, (start // sy) % ny, start % nz, gi, gj, gk, res)
    hf[0], hh[0], hn[0] = h0, h0, start
    slot[start] = 0
    size = 1
    expanded = 0
    found = False
    while size > 0:
        if expanded == limit and not use_field:  # flooding: switch to the goal field
            _fill_field(free, goal, field, start)  # stops once the start is settled
            if field[start] < 0:
                break  # the goal's component does not hold the start
            use_field = True
            flooding = False  # the field already proved reachability
            for pos in range(size):  # re-key the open set, then rebuild the heap in place
                v = hn[pos]
                hv = max(hh[pos], res * field[v] / _W_SCALE)
                hh[pos], hf[pos] = hv, g[v] + hv
            for pos in range(size):
                _sift_up(hf, hh, hn, slot, pos)
        u = hn[0]  # the smallest (f, h, node)
        size = _pop(hf, hh, hn, slot, size)
        slot[u] = _SHUT
        expanded += 1
        if u == goal:
            found = True
            break
        if seen[u]:
            flooding = False  # the two searches met: the goal is reachable
        gu = g[u]
        ui, uj, uk = u // sx, (u // sy) % ny, u % nz
        for q in range(26):
            v = u + offs[q]
            sv = slot[v]
            if sv == _SHUT:
                continue
            gv = gu + cost[q]
            if sv == _NEW:
                hv = _octile(ui + odi[q], uj + odj[q], uk + odk[q], gi, gj, gk, res)
                if use_field:
                    hv = max(hv, res * field[v] / _W_SCALE)
                if size == len(hf):
                    hf, hh, hn = _grow(hf, size), _grow(hh, size), _grow(hn, size)
                g[v], parent[v] = gv, q
                hf[size], hh[size], hn[size] = gv + hv, hv, v
                size += 1
                _sift_up(hf, hh, hn, slot, size - 1)
            elif gv < g[v]:  # a cheaper way to an open node: decrease its key in place
                g[v], parent[v] = gv, q
                hf[sv] = gv + hh[sv]
                _sift_up(hf, hh, hn, slot, sv)
        if flooding and (expanded & 7) == 0:  # a step of the goal-side flood per 8 expansions
            if q_head == q_tail:
                break  # the goal's component is exhausted without meeting the start
            w = queue[q_head]
            q_head += 1
            for q in range(26):
                v = w + offs[q]
                if flat[v] and seen[v] == 0:
                    seen[v] = 1
                    if slot[v] == _SHUT:
                        flooding = False
                    if q_tail == len(queue):
                        queue = _grow(queue, q_tail)
                    queue[q_tail] = v
                    q_tail += 1
    if not found:
        return False, expanded, use_field, np.empty(0, np.int64)
    length = 1
    v = goal
    while v != start:
        v -= offs[parent[v]]
        length += 1
    path = np.empty(length, np.int64)
    v = goal
    for t in range(length - 1, -1, -1):
        path[t] = v
        if t > 0:
            v -= offs[parent[v]]
    return True, expanded, use_field, path


def _run(free: NDArray[np.bool_], start: int, goal: int, res: float, switch_after: int
         ) -> tuple[bool, int, NDArray[np.int64], bool]:
    """Octile A*, switching to ``max(octile, goal field)`` after ``switch_after`` expansions
    (< 0: never). Returns (found, expanded, flat path, whether the goal field was used)."""
    field = np.empty(free.size if switch_after >= 0 else 0, np.int64)  # filled on a switch
    found, expanded, used, path = _search(free, start, goal, res, field, switch_after)
    return bool(found), int(expanded), path, bool(used)


def grid_search(
    free: NDArray[np.bool_], start: tuple[int, int, int], goal: tuple[int, int, int],
    resolution: float = 1.0, switch_after: int = -1,
) -> tuple[bool, int, NDArray[np.int64]]:
    """Optimal 26-connected path between two free nodes of a boolean grid.

    Returns (found, expanded nodes, ``(n, 3)`` node indices from start to goal). Edge costs are
    ``resolution * {1, sqrt 2, sqrt 3}``. ``switch_after`` as in :class:`AStarConfig` (0: the
    goal-field heuristic from the start). Exposed for tests on hand-built grids.
    """
    padded = np.zeros(tuple(s + 2 for s in free.shape), dtype=bool)
    padded[1:-1, 1:-1, 1:-1] = free
    shape = np.array(padded.shape)
    s_flat = int(np.ravel_multi_index(tuple(np.add(start, 1)), padded.shape))
    g_flat = int(np.ravel_multi_index(tuple(np.add(goal, 1)), padded.shape))
    if not (padded.flat[s_flat] and padded.flat[g_flat]):
        return False, 0, np.zeros((0, 3), dtype=np.int64)
    found, expanded, flat, _ = _run(padded, s_flat, g_flat, float(resolution), switch_after)
    idx = np.stack(np.unravel_index(flat, tuple(shape)), axis=-1) - 1
    return bool(found), int(expanded), idx.astype(np.int64)


# ------------------------------------------------------------------------ planner


def _endpoint_node(
    point: NDArray[np.float64], grid: OccupancyGrid, checker: ClearanceChecker
) -> tuple[int, int, int] | None:
    """The nearest free node joined to ``point`` by a clear segment (searching the 4^3 nodes
    around it), or None."""
    base = np.floor(point / grid.resolution).astype(np.int64) - 1
    offs = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    idx = base + offs
    inside = np.all((idx >= 0) & (idx < np.array(grid.blocked.shape)), axis=-1)
    idx = idx[inside]
    idx = idx[~grid.blocked[tuple(idx.T)]]
    if len(idx) == 0:
        return None
    pos = grid.position(idx)
    order = np.lexsort((idx[:, 2], idx[:, 1], idx[:, 0], np.linalg.norm(pos - point, axis=-1)))
    idx, pos = idx[order], pos[order]
    ok = checker.segments_clear(np.broadcast_to(point, pos.shape), pos)
    good = np.flatnonzero(ok)
    if len(good) == 0:
        return None
    i, j, k = (int(x) for x in idx[good[0]])
    return i, j, k


class AStarPlanner:
    """Grid A* with exact shortcutting (see the module docstring)."""

    name = "astar"
    closed_loop = False
    knowledge = ("full", "map")  # plans on the obstacle map

    def __init__(self, config: AStarConfig | None = None, **kwargs: float):
        self.config = config if config is not None else AStarConfig(**kwargs)

    def _resolution(self, scene: Scene) -> float:
        res = self.config.resolution
        n = np.prod(np.floor(scene.size_array / res) + 1)
        if n > self.config.max_nodes:
            res *= float((n / self.config.max_nodes) ** (1.0 / 3.0)) * 1.01
        return res

    def plan(
        self, scene: Scene, *, seed: int | None = None, budget: float | None = None
    ) -> PlanResult:
        """Plan ``scene``; ``seed`` and ``budget`` are ignored (A* is deterministic and
        complete at its resolution)."""
        t0 = time.perf_counter()
        cfg = self.config
        res = self._resolution(scene)
        checker = ClearanceChecker(scene, cfg.d_safe)
        start, goal = scene.start_array, scene.goal_array
        info: dict[str, object] = {"resolution_mm": res, "d_safe_mm": cfg.d_safe}

        def fail(detail: str, expanded: int = 0) -> PlanResult:
            info["detail"] = detail
            return PlanResult(self.name, False, "no_path", start[None].copy(),
                              time.perf_counter() - t0, expanded, 1, info)

        if np.any(checker.point_clearance(np.stack([start, goal])) < cfg.d_safe):
            return fail(f"start or goal closer than d_safe={cfg.d_safe} mm to an obstacle or wall")
        inflation = cfg.grid_inflation(res)
        grid = occupancy_grid(checker.obstacles, scene.size, res, inflation)
        info["grid_shape"] = list(grid.blocked.shape)
        s_node = _endpoint_node(start, grid, checker)
        g_node = _endpoint_node(goal, grid, checker)
        if s_node is None or g_node is None:
            return fail("start or goal has no clear hop to a free grid node")
        free = ~grid.blocked
        # The search needs a blocked outer layer; the wall inflation (> 0) blocks it already.
        for axis in range(3):
            free[(slice(None),) * axis + (0,)] = False
            free[(slice(None),) * axis + (-1,)] = False
        shape = free.shape
        switch = cfg.switch_after
        if switch is None:
            switch = int(np.count_nonzero(free)) // 10
        found, expanded, flat, used_field = _run(
            free, int(np.ravel_multi_index(s_node, shape)),
            int(np.ravel_multi_index(g_node, shape)), res, switch)
        info["goal_field"] = used_field
        if not found:
            return fail("goal not connected to start on the grid", int(expanded))
        nodes = np.stack(np.unravel_index(flat, shape), axis=-1)
        raw = np.vstack([start, grid.position(nodes), goal])
        info["raw_length_mm"] = path_length(raw)
        path = raw
        if cfg.smooth:
            path = smooth_path(raw, checker, rounds=cfg.smooth_rounds)
        if not checker.path_ok(path):  # every segment should be clear by construction
            if checker.path_ok(raw):
                path = raw
            else:
                return fail("no path passed the exact clearance test", expanded)
        info["expanded"] = expanded
        return PlanResult(self.name, True, "goal", path, time.perf_counter() - t0, expanded,
                          count_waypoints(path), info)


@registered(NavigatorInfo(
    "astar", "geometric", "A*", GEOMETRIC_KNOWLEDGE,
    "A* on the obstacles inflated by d_safe, smoothed, flown by the path tracker"))
def make_astar(**kwargs: float) -> AStarPlanner:
    """Registry factory: keyword arguments are :class:`AStarConfig` fields."""
    return AStarPlanner(**kwargs)


def warm_up() -> None:
    """Load (or compile) the search kernel on a tiny grid, so a timed plan measures planning
    rather than numba's one-off start-up (about 0.5 s per process from the cache)."""
    free = np.zeros((4, 4, 4), dtype=bool)
    free[1:3, 1:3, 1:3] = True
    _run(free, int(np.ravel_multi_index((1, 1, 1), free.shape)),
         int(np.ravel_multi_index((2, 2, 2), free.shape)), 1.0, 0)
