"""The cost to go to a goal over a scene's voxel grid: one Dial flood, read anywhere.

Two users need the length of the shortest obstacle-avoiding route from every point of a scene
to its goal: A* (:mod:`nanonav.planners.grid`), as a heuristic that sees walls, and the guided
learned navigators, as a *guidance* signal in their observation and a geodesic potential in
their reward (the NP-IDQN paper's next step: A*'s heuristic information fed to the network).
This module is its one home.

:func:`goal_field` floods a boolean grid from the goal with Dial's algorithm (integer edge
weights, a bucket queue instead of a heap). :class:`CostField` builds that flood for a scene
on A*'s inflated grid (:func:`nanonav.world.grids.inflated_grid`: nodes closer than
``sqrt(d_safe^2 + 3 res^2 / 4)`` to an obstacle or a wall are blocked) and reads it at any point
``p`` as

    C(p) = min over the free nodes x of the 4 x 4 x 4 block around p of  field(x) + |p - x|

(mm): the cost to walk straight to a nearby node and follow the grid from there. It is
continuous inside a cell, within a grid step of the true cost to go, defined next to obstacles
(where the nearest node is blocked; inside an obstacle's inflation the 8 x 8 x 8 block is
searched) and infinite only where no node of the block reaches the goal. The *direction of
steepest descent* is minus its central differences over half a grid step, normalised: along
the shortest route, around obstacles rather than into them, which a straight line to the goal
is not.

The grid is the finest of ``resolution_mm`` and the resolution that keeps it within
``max_nodes`` nodes, so a field costs about the same at every workspace size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from nanonav.world.cache import IdentityCache
from nanonav.world.grids import inflated_grid, nearest_free
from nanonav.world.physics import D_SAFE
from nanonav.world.scenes import Scene
from nanonav.world.validate import check_settings, nonnegative, positive, whole

FloatArray = NDArray[np.float64]


#: Integer edge weights of the goal-side lower-bound flood, in 1/1000 of a grid step: each is
#: at most 1000 x the true cost (1, sqrt 2, sqrt 3), rounded down, and the axis move one less,
#: so the bound stays below the true cost with room for floating-point rounding.
W_SCALE = 1000.0
W_STEPS = (999, 1414, 1732)


@numba.njit(cache=True)
def _dial(free, goal, cap, dist, stop):  # noqa: C901  (one tight loop in one piece)
    """:func:`goal_field` into ``dist`` with at most ``cap`` bucket entries alive at once;
    False if that was too few (the arrays are not grown inside the loop: rebinding them there
    slows numba's loop down)."""
    _, ny, nz = free.shape
    flat = free.ravel()
    sy = nz
    sx = ny * nz
    offs = np.empty(26, np.int64)
    w = np.empty(26, np.int64)
    steps = np.array(W_STEPS, np.int64)
    m = 0
    for di in range(-1, 2):
        for dj in range(-1, 2):
            for dk in range(-1, 2):
                if di != 0 or dj != 0 or dk != 0:
                    offs[m] = di * sx + dj * sy + dk
                    w[m] = steps[abs(di) + abs(dj) + abs(dk) - 1]
                    m += 1
    nb = w.max() + 1  # live entries lie within [cur, cur + max weight]
    dist[:] = -1
    head = np.full(nb, -1, np.int64)  # bucket lists, first in first out (memory locality)
    tail = np.full(nb, -1, np.int64)
    enode = np.empty(cap, np.int64)
    enext = np.empty(cap, np.int64)  # next entry in a bucket, or in the free list
    spare = -1  # free list of recycled entries
    enode[0], enext[0] = goal, -1
    head[0] = tail[0] = 0
    used = 1
    live = 1
    dist[goal] = 0
    cur = 0
    while live > 0:
        if stop >= 0 and 0 <= dist[stop] < cur:  # every node nearer than ``cur`` is settled
            for t in range(len(dist)):
                if dist[t] < 0 or dist[t] > cur:
                    dist[t] = cur  # unsettled: its cost to go is at least ``cur``
            return True
        b0 = cur % nb
        e = head[b0]
        head[b0] = tail[b0] = -1
        while e >= 0:
            u = enode[e]
            nxt = enext[e]
            enext[e] = spare
            spare = e
            e = nxt
            live -= 1
            if dist[u] != cur:
                continue  # stale: settled earlier at a smaller cost
            for q in range(26):
                v = u + offs[q]
                if not flat[v]:
                    continue
                nd = cur + w[q]
                dv = dist[v]
                if dv < 0 or nd < dv:
                    dist[v] = nd
                    if spare >= 0:
                        t = spare
                        spare = enext[t]
                    elif used < cap:
                        t = used
                        used += 1
                    else:
                        return False
                    b = nd % nb
                    enode[t], enext[t] = v, -1
                    if tail[b] < 0:
                        head[b] = t
                    else:
                        enext[tail[b]] = t
                    tail[b] = t
                    live += 1
        cur += 1
    return True


def goal_field(free: NDArray[np.bool_], goal: int, stop: int = -1) -> NDArray[np.int64]:
    """Cost to go from every free node to ``goal`` under the integer edge weights
    :data:`W_STEPS` (a grid with a blocked outer layer; -1: not connected), flat.

    With ``stop`` >= 0 (the start's flat index) the flood stops once that node is settled at
    cost ``c``, and every node not settled by then reads the level ``R > c`` reached (a lower
    bound of its cost, as Dial settles nodes in order of cost). That is ``min(field, R)``,
    still admissible and consistent, and it floods only the nodes nearer the goal than the
    start; A* barely needs more, as a node with ``h >= R`` already has ``f`` at the optimum.

    Dial's algorithm: the weights are small integers, so a circular array of bucket lists
    replaces the heap (no sift, far cheaper per node than a heap). As
    every weight is at most 1000 x the true edge cost, the result is a shortest-path distance
    in a graph with cheaper edges: ``res * field / 1000`` never exceeds the true cost to go
    and changes across an edge by at most that edge's cost, so it is an admissible and
    consistent A* heuristic that, unlike the octile distance, knows about walls.
    """
    dist = np.empty(free.size, np.int64)
    fill_field(free, goal, dist, stop)
    return dist


@numba.njit(cache=True)
def fill_field(free, goal, dist, stop):
    """:func:`goal_field` into ``dist``, retrying with more bucket entries if needed."""
    cap = free.size // 8 + 4096  # live entries: about the flood front (recycled)
    while not _dial(free, goal, cap, dist, stop):
        cap *= 2


@dataclass(frozen=True)
class FieldConfig:
    """How a :class:`CostField` grids its scene.

    Attributes:
        resolution_mm: the finest grid step, mm.
        max_nodes: the most grid nodes; a larger workspace takes a coarser step. 2^18 keeps a
            100 mm scene at 1.58 mm, fine enough to keep the maze family's corridors open
            (2 mm closes them).
        d_safe: clearance the grid keeps from obstacles and walls, mm (A*'s).
    """

    resolution_mm: float = positive(1.0)
    max_nodes: int = whole(1 << 18, low=64)
    d_safe: float = nonnegative(D_SAFE)

    def __post_init__(self) -> None:
        check_settings(self)

    def resolution(self, size: FloatArray) -> float:
        """The grid step for a workspace of ``size`` (mm)."""
        nodes = float(np.prod(np.asarray(size, dtype=np.float64) + self.resolution_mm))
        coarse = (nodes / self.max_nodes) ** (1.0 / 3.0) * self.resolution_mm
        return max(self.resolution_mm, coarse * 1.0001)


class CostField:
    """The cost to go to ``scene``'s goal from every point of it (module docstring).

    Args:
        scene: the scene as the user of the field knows it (its obstacles and walls block).
        config: grid settings.

    Attributes:
        resolution: the grid step, mm.
        field: ``(nx, ny, nz)`` float32 cost to go of each node, mm (inf: blocked or cut off).
        start_cost: ``C(start)``, mm (inf when the start cannot reach the goal).
    """

    def __init__(self, scene: Scene, config: FieldConfig | None = None) -> None:
        self.config = config if config is not None else FieldConfig()
        self.scene = scene
        res = self.config.resolution(scene.size)
        self.resolution = res
        blocked = inflated_grid(scene, self.config.d_safe, res).blocked
        self.field = np.full(blocked.shape, np.inf, dtype=np.float32)
        goal = nearest_free(scene.goal_array, blocked, res)
        if goal is not None:
            steps = goal_field(~blocked, int(np.ravel_multi_index(goal, blocked.shape)))
            reached = steps >= 0
            self.field.reshape(-1)[reached] = steps[reached] * (res / W_SCALE)
        self.start_cost = float(self.cost(scene.start_array[None])[0])

    def cost(self, points: FloatArray) -> FloatArray:
        """``C(p)`` at ``(n, 3)`` points, mm (inf where no nearby node reaches the goal)."""
        return self.read(points)[0]

    def read(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(C(p) (n,) mm, direction of steepest descent (n, 3) unit vectors)`` at ``(n, 3)``
        points (the direction is zero where ``C`` is infinite around the point)."""
        p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        cost = np.empty(len(p))
        direction = np.empty((len(p), 3))
        _read_field(self.field, self.resolution, p, cost, direction)
        return cost, direction


@numba.njit(cache=True)
def _block_cost(field, res, x, y, z, reach):
    """min over the nodes of the (2 reach + 2)^3 block around a point of field + distance."""
    nx, ny, nz = field.shape
    i0 = math.floor(x / res) - reach
    j0 = math.floor(y / res) - reach
    k0 = math.floor(z / res) - reach
    span = 2 * reach + 2
    best = np.inf
    for i in range(max(i0, 0), min(i0 + span, nx)):
        dx = x - i * res
        for j in range(max(j0, 0), min(j0 + span, ny)):
            dy = y - j * res
            for k in range(max(k0, 0), min(k0 + span, nz)):
                f = field[i, j, k]
                if f < best:
                    dz = z - k * res
                    c = f + math.sqrt(dx * dx + dy * dy + dz * dz)
                    if c < best:
                        best = c
    return best


@numba.njit(cache=True)
def _cost_at(field, res, x, y, z):
    """``C(p)`` of the module docstring at one point: the 4^3 block around it, else (a point
    inside an obstacle's inflation, where every node of that block is blocked) the 8^3 block,
    which reaches a free node from anywhere outside the obstacles themselves."""
    best = _block_cost(field, res, x, y, z, 1)
    if best == np.inf:
        best = _block_cost(field, res, x, y, z, 3)
    return best


@numba.njit(cache=True)
def _read_field(field, res, points, cost, direction):
    """:meth:`CostField.read` into ``cost`` and ``direction``."""
    h = 0.5 * res
    for n in range(len(points)):
        x, y, z = points[n, 0], points[n, 1], points[n, 2]
        here = _cost_at(field, res, x, y, z)
        cost[n] = here
        norm = 0.0
        for a in range(3):
            ex, ey, ez = h * (a == 0), h * (a == 1), h * (a == 2)
            lo = _cost_at(field, res, x - ex, y - ey, z - ez)
            hi = _cost_at(field, res, x + ex, y + ey, z + ez)
            g = 0.0
            if math.isfinite(lo) and math.isfinite(hi):
                g = (hi - lo) / (2.0 * h)
            elif math.isfinite(hi) and math.isfinite(here):
                g = (hi - here) / h
            elif math.isfinite(lo) and math.isfinite(here):
                g = (here - lo) / h
            direction[n, a] = -g
            norm += g * g
        norm = math.sqrt(norm)
        for a in range(3):
            direction[n, a] = direction[n, a] / norm if norm > 0.0 else 0.0


class FieldCache:
    """Cost fields of recently seen scenes (least recently used dropped first), so a training
    env that reuses its scenes floods each once. Keyed by the scene object (a scene held here
    is kept alive, so its identity is not reused). A field of the default grid takes up to
    about 1 MB, so the default ``size`` holds up to about 1 GB."""

    def __init__(self, config: FieldConfig | None = None, size: int = 1024) -> None:
        self.config = config if config is not None else FieldConfig()
        self.size = int(size)
        self._fields: IdentityCache[Scene, CostField] = IdentityCache(self.size)
        self.built = 0  # floods computed (the rest were cache hits)

    def field(self, scene: Scene) -> CostField:
        """The cost field of ``scene``'s static obstacles (built on first use)."""
        return self._fields.get(scene, self._flood)

    def _flood(self, scene: Scene) -> CostField:
        self.built += 1
        return CostField(scene, self.config)


class RowFields:
    """The cost field each of ``n`` robots reads and its cost to go at its episode's start.

    The env assigns a robot the field of its scene at every reset; a learned navigator at
    ``local`` knowledge reassigns one whenever the robot's sensed scene grows (keeping the
    start cost, so progress stays measured against the first estimate).
    """

    def __init__(self, n: int, cache: FieldCache | None = None) -> None:
        self.cache = cache if cache is not None else FieldCache()
        self.fields: list[CostField | None] = [None] * n
        self.start_cost = np.full(n, np.inf)

    def assign(self, rows: NDArray[np.integer], scenes: list[Scene],
               positions: FloatArray | None = None) -> None:
        """Give ``rows`` the fields of ``scenes``; with ``positions`` (mm) also restart their
        start cost there (a new episode)."""
        for k, (r, scene) in enumerate(zip(np.asarray(rows).tolist(), scenes, strict=True)):
            f = self.cache.field(scene)
            self.fields[r] = f
            if positions is not None:
                self.start_cost[r] = float(f.cost(np.asarray(positions)[k][None])[0])

    def read(self, rows: NDArray[np.integer], positions: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
        """``(cost (n,) mm, direction (n, 3))`` of ``rows`` at ``positions`` ``(n, 3)``, each
        on its own field (robots sharing a field are read in one call)."""
        rows = np.asarray(rows, dtype=np.int64)
        p = np.asarray(positions, dtype=np.float64)
        cost = np.full(len(rows), np.inf)
        direction = np.zeros((len(rows), 3))
        groups: dict[int, list[int]] = {}
        for k, r in enumerate(rows.tolist()):
            groups.setdefault(id(self.fields[r]), []).append(k)
        for ks in groups.values():
            f = self.fields[int(rows[ks[0]])]
            if f is None:
                continue
            cost[ks], direction[ks] = f.read(p[ks])
        return cost, direction
