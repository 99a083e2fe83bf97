"""The grid-search toolkit every grid navigator shares: one home for each piece.

* :data:`MOVES`, the 26 moves of a voxel grid, and :func:`move_table`, their flat offsets,
  exact integer lengths (units of ``1 / SCALE`` mm) and unit directions on one grid;
* the indexed binary heap (:func:`heap_less`, :func:`heap_sift_up`, :func:`heap_sift_down`,
  :func:`heap_pop`): one entry per node and ``slot[node]`` its heap index, keys
  ``(f, h, node)`` ordered lexicographically, so ties are broken deterministically;
* A*'s compiled search (:func:`astar_search`; :func:`grid_search` on a hand-built grid);
* the endpoint rule (:func:`endpoint_node`): a point joins the grid at its nearest free node
  reached by a clear hop.

The grids are :func:`nanonav.world.grids.inflated_grid`'s: a node is blocked when it lies closer
than the inflation to an obstacle or a wall, and the outer layer is blocked too (the searches
read no bounds).

**A*'s search** (:func:`astar_search`) keys its heap (f, h, node index), so ties are broken
towards the goal, with the exact octile-3D heuristic
``sqrt(3) d1 + sqrt(2) (d2 - d1) + (d3 - d2)`` over the sorted axis offsets ``d1 <= d2 <= d3``,
which is the true 26-connected distance in free space (admissible and consistent), so A*
returns the optimal grid path. A flood from the goal runs alongside, so a goal sealed off from
the start is reported as not found after exploring only the smaller of the two regions.

Behind walls (mazes, porous media) the octile distance is blind and A* floods most of the grid.
So after ``switch_after`` expansions the search carries on with ``max(octile, goal field)``:
the cost to go under integer edge weights just below the true ones, computed by one Dial's
algorithm flood from the goal (:func:`nanonav.world.costfield.fill_field`: bucket lists, no
heap, far cheaper per node than an A* expansion) that stops once it has settled the start. It
is a shortest-path distance over cheaper edges, so it is admissible and consistent, and A*
then expands little more than the path; the grid optimum is unchanged (the particular optimal
path that ties pick may differ).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from nanonav.planners.paths import ClearanceChecker
from nanonav.world.costfield import W_SCALE, fill_field
from nanonav.world.geometry import OccupancyGrid

#: The 26 grid moves (di, dj, dk), each axis in {-1, 0, 1}, in lexicographic order (move
#: ``25 - q`` is the reverse of move ``q``): the one table every grid search uses.
MOVES = np.array([(di, dj, dk) for di in (-1, 0, 1) for dj in (-1, 0, 1) for dk in (-1, 0, 1)
                  if (di, dj, dk) != (0, 0, 0)], dtype=np.int64)

#: Integer move lengths are in units of ``1 / SCALE`` mm, each rounded up, so costs equal in
#: exact arithmetic are equal in the machine too (D* Lite's keys; ``sipp``'s move times).
SCALE = 1e9


# ------------------------------------------------------------------ moves


@numba.njit(cache=True)
def move_table(sx, sy, res):
    """The 26 moves on a grid of strides ``sx``, ``sy`` and 1 and step ``res`` mm: flat
    offsets, integer lengths (``1 / SCALE`` mm, rounded up) and unit directions. Move
    ``25 - q`` is the reverse of move ``q``."""
    offs = np.empty(26, np.int64)
    length = np.empty(26, np.int64)
    unit = np.empty((26, 3), np.float64)
    for m in range(26):
        di, dj, dk = MOVES[m, 0], MOVES[m, 1], MOVES[m, 2]
        offs[m] = di * sx + dj * sy + dk
        n = math.sqrt(di * di + dj * dj + dk * dk)
        length[m] = np.int64(math.ceil(SCALE * res * n))
        unit[m, 0], unit[m, 1], unit[m, 2] = di / n, dj / n, dk / n
    return offs, length, unit


# ------------------------------------------------------------------- heap


@numba.njit(cache=True, inline="always")
def heap_less(fa: float, ha: float, na: int, fb: float, hb: float, nb: int) -> bool:
    """Whether key ``(fa, ha, na)`` comes before ``(fb, hb, nb)`` (lexicographic order)."""
    if fa != fb:
        return fa < fb
    if ha != hb:
        return ha < hb
    return na < nb


@numba.njit(cache=True, inline="always")
def _heap_move(hf, hh, hn, slot, dst, src):
    """Entry ``src`` moves to heap index ``dst`` (``slot`` follows it)."""
    hf[dst], hh[dst], hn[dst] = hf[src], hh[src], hn[src]
    slot[hn[dst]] = dst


@numba.njit(cache=True, inline="always")
def heap_sift_up(hf, hh, hn, slot, pos):
    """Move heap entry ``pos`` up to its place, keeping ``slot[node]`` = its heap index."""
    fv, hv, v = hf[pos], hh[pos], hn[pos]
    while pos > 0:
        par = (pos - 1) >> 1
        if not heap_less(fv, hv, v, hf[par], hh[par], hn[par]):
            break
        _heap_move(hf, hh, hn, slot, pos, par)
        pos = par
    hf[pos], hh[pos], hn[pos] = fv, hv, v
    slot[v] = pos


@numba.njit(cache=True, inline="always")
def heap_sift_down(hf, hh, hn, slot, pos, size):
    """Move heap entry ``pos`` down to its place in a heap of ``size`` entries, keeping
    ``slot[node]`` = its heap index."""
    fv, hv, v = hf[pos], hh[pos], hn[pos]
    while True:
        c = 2 * pos + 1
        if c >= size:
            break
        if c + 1 < size and heap_less(hf[c + 1], hh[c + 1], hn[c + 1], hf[c], hh[c], hn[c]):
            c += 1
        if not heap_less(hf[c], hh[c], hn[c], fv, hv, v):
            break
        _heap_move(hf, hh, hn, slot, pos, c)
        pos = c
    hf[pos], hh[pos], hn[pos] = fv, hv, v
    slot[v] = pos


@numba.njit(cache=True, inline="always")
def heap_pop(hf, hh, hn, slot, size):
    """Remove the heap's top entry (``size`` entries before); the new size."""
    size -= 1
    if size > 0:
        hf[0], hh[0], hn[0] = hf[size], hh[size], hn[size]
        heap_sift_down(hf, hh, hn, slot, 0, size)
    return size


# ------------------------------------------------------------------ A*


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


_NEW = -1  # slot values: never reached
_SHUT = -2  # closed (expanded) or blocked


@numba.njit(cache=True)
def _search(free, start, goal, res, field, limit):  # noqa: C901  (one tight loop in one piece)
    """A* over the free nodes of a 3D grid whose outer layer is blocked (no bounds checks).

    ``free`` is a C-ordered 3D bool array; ``start``/``goal`` are flat indices. The open set is
    an indexed binary heap (one entry per node, decrease-key in place). The heuristic is the
    octile distance, then ``max(octile, res * field / W_SCALE)`` once ``limit`` >= 0
    expansions have passed
    (``field``, a buffer of one int64 per node, is then filled by :func:`fill_field` and the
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
            fill_field(free, goal, field, start)  # stops once the start is settled
            if field[start] < 0:
                break  # the goal's component does not hold the start
            use_field = True
            flooding = False  # the field already proved reachability
            for pos in range(size):  # re-key the open set, then rebuild the heap in place
                v = hn[pos]
                hv = max(hh[pos], res * field[v] / W_SCALE)
                hh[pos], hf[pos] = hv, g[v] + hv
            for pos in range(size):
                heap_sift_up(hf, hh, hn, slot, pos)
        u = hn[0]  # the smallest (f, h, node)
        size = heap_pop(hf, hh, hn, slot, size)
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
                    hv = max(hv, res * field[v] / W_SCALE)
                if size == len(hf):
                    hf, hh, hn = _grow(hf, size), _grow(hh, size), _grow(hn, size)
                g[v], parent[v] = gv, q
                hf[size], hh[size], hn[size] = gv + hv, hv, v
                size += 1
                heap_sift_up(hf, hh, hn, slot, size - 1)
            elif gv < g[v]:  # a cheaper way to an open node: decrease its key in place
                g[v], parent[v] = gv, q
                hf[sv] = gv + hh[sv]
                heap_sift_up(hf, hh, hn, slot, sv)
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


def astar_search(free: NDArray[np.bool_], start: int, goal: int, res: float,
                 switch_after: int) -> tuple[bool, int, NDArray[np.int64], bool]:
    """A* from flat node ``start`` to ``goal`` over ``free`` (a C-ordered 3D grid of step
    ``res`` mm whose outer layer is blocked): octile A*, switching to ``max(octile, goal
    field)`` after ``switch_after`` expansions (< 0: never). Returns (found, expanded, flat
    path from start to goal, whether the goal field was used)."""
    field = np.empty(free.size if switch_after >= 0 else 0, np.int64)  # filled on a switch
    found, expanded, used, path = _search(free, start, goal, res, field, switch_after)
    return bool(found), int(expanded), path, bool(used)


def grid_search(
    free: NDArray[np.bool_], start: tuple[int, int, int], goal: tuple[int, int, int],
    resolution: float = 1.0, switch_after: int = -1,
) -> tuple[bool, int, NDArray[np.int64]]:
    """Optimal 26-connected path between two free nodes of a boolean grid.

    Returns (found, expanded nodes, ``(n, 3)`` node indices from start to goal). Edge costs are
    ``resolution * {1, sqrt 2, sqrt 3}``. ``switch_after`` as in :func:`astar_search` (0: the
    goal-field heuristic from the start). For tests on hand-built grids (it pads the grid
    with a blocked layer).
    """
    padded = np.zeros(tuple(s + 2 for s in free.shape), dtype=bool)
    padded[1:-1, 1:-1, 1:-1] = free
    shape = np.array(padded.shape)
    s_flat = int(np.ravel_multi_index(tuple(np.add(start, 1)), padded.shape))
    g_flat = int(np.ravel_multi_index(tuple(np.add(goal, 1)), padded.shape))
    if not (padded.flat[s_flat] and padded.flat[g_flat]):
        return False, 0, np.zeros((0, 3), dtype=np.int64)
    found, expanded, flat, _ = astar_search(padded, s_flat, g_flat, float(resolution),
                                            switch_after)
    idx = np.stack(np.unravel_index(flat, tuple(shape)), axis=-1) - 1
    return bool(found), int(expanded), idx.astype(np.int64)


# --------------------------------------------------------------- endpoints


def endpoint_node(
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
