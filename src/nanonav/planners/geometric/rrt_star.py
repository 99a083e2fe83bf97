"""RRT*: an anytime, asymptotically optimal sampling planner in continuous 3D.

Each iteration draws a sample (the goal with probability ``goal_bias``; after the first
solution, uniformly from the prolate hyperspheroid of points that could still improve it, the
"informed" set of Gammell et al.), steers from the nearest vertex by at most ``step``, and then

* **chooses the parent** among its k(n) = k_rrt log n nearest vertices (k-nearest RRT* of
  Karaman & Frazzoli, k_rrt = ``gamma_factor`` e (1 + 1/3), at most ``max_neighbours`` and none
  farther than 3 steps: the neighbourhood shrinks as the tree fills in) that gives the cheapest
  cost to come through a clear edge, and
* **rewires** those neighbours through the new vertex where that is cheaper, lowering the cost of
  each rewired vertex's whole subtree by the same amount (the tree stays consistent: every
  vertex's cost is its parent's cost plus the edge length).

Every edge is checked with the exact continuous segment test at clearance ``d_safe`` (obstacles
and walls; :func:`~nanonav.planners.base.segment_clearance_kernel`). Candidate parents are tried
in order of cost, so most iterations check one or two edges, and a rewiring edge is checked only
when it would lower a cost. Nearest-neighbour queries use a k-d tree rebuilt whenever the
vertices added since the last build exceed an eighth of it, plus a scan of that short tail, so a
query never scans the whole tree.

The loop runs compiled (numba) in chunks of iterations; the random numbers come from the seeded
NumPy generator in pools that the chunks consume in a fixed order, so an iteration budget gives
the same tree for the same seed. The search stops at ``max_iterations`` or after the time budget
(checked between chunks of a few milliseconds) and returns the best path found, post-processed
with the same exact shortcut and corner-cutting passes as A* (the tree's own cost is
``info["tree_cost_mm"]``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from nanonav.planners.api import PlanResult, register_planner
from nanonav.planners.paths import ClearanceChecker, count_waypoints, smooth_path
from nanonav.world.kernels import segment_clearance_kernel
from nanonav.world.physics import D_SAFE
from nanonav.world.scenes import Scene

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Chunk statuses of the compiled loop.
_DONE, _POOL, _FULL, _OPTIMAL, _REINDEX = 0, 1, 2, 3, 4
_CHUNK = 256  # iterations per compiled call: the time budget is checked this often
_POOL_SIZE = 1 << 14
_U_PER_IT, _Z_PER_IT, _TRIES = 24, 60, 20  # most random numbers one iteration may take


@dataclass(frozen=True)
class RRTStarConfig:
    """Settings of RRT*.

    Attributes:
        d_safe: clearance every edge keeps from obstacles and walls, mm.
        step_fraction: steer step as a fraction of the workspace's largest side.
        goal_bias: probability of sampling the goal itself.
        gamma_factor: multiplies the theoretical lower bound e (1 + 1/3) of the k-nearest
            constant k_rrt (> 1 keeps asymptotic optimality).
        max_neighbours: at most this many nearest vertices of the radius set are considered
            (above the k-nearest RRT* bound e (1 + 1/3) log n for any practical n).
        max_iterations: iteration budget (None: unlimited; set it for deterministic runs).
        time_budget_s: wall-clock budget, s, when ``plan`` gets no ``budget`` (None: unlimited;
            a time budget is not deterministic, an iteration budget is).
        informed: sample the informed set once a solution exists.
        smooth: shortcut and corner-cut the returned path (the tree is left as it is).
        keep_tree: put a :class:`TreeSnapshot` of the final tree in ``info["tree"]`` (for tests
            and plots; off by default to keep results small).
    """

    d_safe: float = D_SAFE
    step_fraction: float = 0.05
    goal_bias: float = 0.05
    gamma_factor: float = 1.5
    max_neighbours: int = 48
    max_iterations: int | None = None
    time_budget_s: float | None = 1.0
    informed: bool = True
    smooth: bool = True
    keep_tree: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.d_safe) and self.d_safe >= 0):
            raise ValueError(f"d_safe: must be >= 0 mm, got {self.d_safe}")
        if not 0 < self.step_fraction <= 1:
            raise ValueError(f"step_fraction: must be in (0, 1], got {self.step_fraction}")
        if not 0 <= self.goal_bias < 1:
            raise ValueError(f"goal_bias: must be in [0, 1), got {self.goal_bias}")
        if not self.gamma_factor > 0 or self.max_neighbours < 1:
            raise ValueError("gamma_factor/max_neighbours: must be > 0 and >= 1")
        if self.max_iterations is not None and self.max_iterations < 1:
            raise ValueError(f"max_iterations: must be >= 1 or None, got {self.max_iterations}")
        if self.time_budget_s is not None and not self.time_budget_s > 0:
            raise ValueError(f"time_budget_s: must be > 0 s or None, got {self.time_budget_s}")
        if self.max_iterations is None and self.time_budget_s is None:
            raise ValueError("max_iterations/time_budget_s: set at least one budget")


@dataclass(frozen=True)
class TreeSnapshot:
    """Copies of a tree's arrays: positions ``(n, 3)`` mm, parent indices (-1 for the root) and
    costs to come, mm."""

    pos: FloatArray
    parent: IntArray
    cost: FloatArray


# ------------------------------------------------------------------ compiled kernels


_LEAF = 8  # vertices per k-d tree leaf


@numba.njit(cache=True)
def _kd_build(pos, m):
    """A balanced k-d tree over vertices ``0 .. m-1``: each node splits its range of ``perm`` at
    the median along the axis of widest extent. Returns (perm, node arrays) where a node ``i``
    covers ``perm[lo[i]:hi[i]]`` and is a leaf when ``left[i] < 0``."""
    perm = np.arange(m)
    cap = 4 * (m // _LEAF + 1) + 1
    lo = np.zeros(cap, np.int64)
    hi = np.zeros(cap, np.int64)
    dim = np.zeros(cap, np.int64)
    split = np.zeros(cap)
    left = np.full(cap, -1, np.int64)
    right = np.full(cap, -1, np.int64)
    hi[0] = m
    count = 1
    stack = np.empty(cap, np.int64)
    stack[0] = 0
    top = 0
    while top >= 0:
        node = stack[top]
        top -= 1
        a, b = lo[node], hi[node]
        if b - a <= _LEAF:
            continue
        seg = perm[a:b]
        best_ext, axis = -1.0, 0
        for k in range(3):
            ext = pos[seg, k].max() - pos[seg, k].min()
            if ext > best_ext:
                best_ext, axis = ext, k
        perm[a:b] = seg[np.argsort(pos[seg, axis], kind="mergesort")]
        mid = (a + b) // 2
        dim[node], split[node] = axis, pos[perm[mid], axis]
        left[node], right[node] = count, count + 1
        lo[count], hi[count], lo[count + 1], hi[count + 1] = a, mid, mid, b
        stack[top + 1], stack[top + 2] = count, count + 1
        top += 2
        count += 2
    return perm, lo, hi, dim, split, left, right


@numba.njit(cache=True, inline="always")
def _heap_push(hd, hv, size, k, d2, v):
    """Offer (d2, v) to a max-heap of the ``k`` smallest distances; returns the new size."""
    if size < k:
        pos = size
        size += 1
        while pos > 0 and hd[(pos - 1) // 2] < d2:
            hd[pos], hv[pos] = hd[(pos - 1) // 2], hv[(pos - 1) // 2]
            pos = (pos - 1) // 2
        hd[pos], hv[pos] = d2, v
    elif d2 < hd[0]:
        pos = 0
        while True:
            c = 2 * pos + 1
            if c >= size:
                break
            if c + 1 < size and hd[c + 1] > hd[c]:
                c += 1
            if hd[c] <= d2:
                break
            hd[pos], hv[pos] = hd[c], hv[c]
            pos = c
        hd[pos], hv[pos] = d2, v
    return size


@numba.njit(cache=True)
def _knn(x, k, r2, pos, kd, built, n, out_v, out_d):
    """The ``k`` vertices nearest to ``x`` within squared distance ``r2``: the k-d tree over
    vertices ``0 .. built-1`` plus a scan of the unindexed tail ``built .. n-1``. Writes them
    nearest first into ``out_v``/``out_d`` (distances) and returns how many."""
    perm, lo, hi, dim, split, left, right = kd
    hd = np.empty(k)
    hv = np.empty(k, np.int64)
    size = 0
    stack = np.empty(128, np.int64)
    bound = np.empty(128)
    top = 0
    stack[0], bound[0] = 0, 0.0
    if built == 0:
        top = -1
    while top >= 0:
        node, b = stack[top], bound[top]
        top -= 1
        if b > r2 or (size == k and b >= hd[0]):
            continue
        if left[node] < 0:
            for t in range(lo[node], hi[node]):
                v = perm[t]
                d2 = (pos[v, 0] - x[0]) ** 2 + (pos[v, 1] - x[1]) ** 2 + (pos[v, 2] - x[2]) ** 2
                if d2 <= r2 and (size < k or d2 < hd[0]):
                    size = _heap_push(hd, hv, size, k, d2, v)
            continue
        diff = x[dim[node]] - split[node]
        near, far = (left[node], right[node]) if diff < 0 else (right[node], left[node])
        stack[top + 1], bound[top + 1] = far, max(b, diff * diff)
        stack[top + 2], bound[top + 2] = near, b
        top += 2
    for v in range(built, n):
        d2 = (pos[v, 0] - x[0]) ** 2 + (pos[v, 1] - x[1]) ** 2 + (pos[v, 2] - x[2]) ** 2
        if d2 <= r2 and (size < k or d2 < hd[0]):
            size = _heap_push(hd, hv, size, k, d2, v)
    order = np.argsort(hd[:size], kind="mergesort")
    for j in range(size):
        out_v[j] = hv[order[j]]
        out_d[j] = math.sqrt(hd[order[j]])
    return size


@numba.njit(cache=True)
def _clear(p, q, obs, thr):
    """Whether the segment p -> q keeps clearance ``thr`` (``obs``: the checker's arrays)."""
    c = segment_clearance_kernel(p.reshape(1, 3), q.reshape(1, 3), obs[0], obs[1], obs[2],
                                 obs[3], obs[4], thr)
    return c[0] >= thr


@numba.njit(cache=True)
def _sample(out, uni, nrm, si, geo, lo, hi, goal, centre, rot, informed, best, c_min):
    """Write a sample into ``out``, consuming the pools at cursors ``si[4]``/``si[5]``."""
    goal_bias = geo[3]
    u = uni[si[4]]
    si[4] += 1
    if u < goal_bias:
        out[:] = goal
        return
    if informed and best < np.inf:
        a1 = best / 2.0
        a2 = math.sqrt(max(best * best - c_min * c_min, 0.0)) / 2.0
        for _ in range(_TRIES):
            z0, z1, z2 = nrm[si[5]], nrm[si[5] + 1], nrm[si[5] + 2]
            si[5] += 3
            s = uni[si[4]] ** (1.0 / 3.0) / max(math.sqrt(z0 * z0 + z1 * z1 + z2 * z2), 1e-300)
            si[4] += 1
            e0, e1, e2 = a1 * z0 * s, a2 * z1 * s, a2 * z2 * s
            inside = True
            for k in range(3):
                out[k] = centre[k] + rot[k, 0] * e0 + rot[k, 1] * e1 + rot[k, 2] * e2
                inside = inside and lo[k] <= out[k] <= hi[k]
            if inside:
                return
    for k in range(3):
        out[k] = lo[k] + uni[si[4] + k] * (hi[k] - lo[k])
    si[4] += 3


@numba.njit(cache=True)
def _reparent(v, p, new_cost, tr, si, sf, stack):
    """Hang ``v`` under ``p`` and lower its subtree's costs alike (updating the best goal)."""
    _, parent, cost, first, sib, goal_edge = tr
    old = parent[v]
    if first[old] == v:
        first[old] = sib[v]
    else:
        c = first[old]
        while sib[c] != v:
            c = sib[c]
        sib[c] = sib[v]
    parent[v] = p
    sib[v] = first[p]
    first[p] = v
    delta = cost[v] - new_cost
    top = 0
    stack[0] = v
    while top >= 0:
        u = stack[top]
        top -= 1
        cost[u] -= delta
        if goal_edge[u] >= 0.0 and cost[u] + goal_edge[u] < sf[0]:
            sf[0] = cost[u] + goal_edge[u]
            si[1] = u
        c = first[u]
        while c >= 0:
            top += 1
            stack[top] = c
            c = sib[c]


@numba.njit(cache=True)
def _grow(tr, kd, si, sf, hist, pools, geo, vecs, obs, it_limit, max_nb, informed):  # noqa: C901
    """Run RRT* iterations until ``it_limit`` (or a pool runs low, the arrays fill up, the
    k-d tree's unindexed tail grows long, or the straight line is reached). State lives in the
    arrays; returns a chunk status.

    ``si``: n, best node, rewires, iterations, uniform cursor, normal cursor, history count,
    first-solution iteration, vertices in the k-d tree. ``sf``: best cost. ``geo``: step,
    k_rrt, r_max, goal_bias, clearance threshold, c_min. ``vecs``: lo, hi, goal, centre
    (rows), ``rot`` below them.
    """
    pos, parent, cost, first, sib, goal_edge = tr
    uni, nrm = pools
    step, k_rrt, r_max, thr, c_min = geo[0], geo[1], geo[2], geo[4], geo[5]
    lo, hi, goal, centre, rot = vecs[0], vecs[1], vecs[2], vecs[3], vecs[4:7]
    x = np.empty(3)
    x_new = np.empty(3)
    one_v = np.empty(1, np.int64)
    one_d = np.empty(1)
    cand = np.empty(max_nb + 1, np.int64)
    cand_d = np.empty(max_nb + 1)
    stack = np.empty(len(parent), np.int64)
    built = si[8]
    while si[3] < it_limit:
        n = si[0]
        if n >= len(parent) - 1:
            return _FULL
        if n - built > max(512, built // 8):
            return _REINDEX
        if si[4] + _U_PER_IT > len(uni) or si[5] + _Z_PER_IT > len(nrm):
            return _POOL
        if sf[0] <= c_min * (1.0 + 1e-9):
            return _OPTIMAL  # nothing is shorter than the straight line
        si[3] += 1
        _sample(x, uni, nrm, si, geo, lo, hi, goal, centre, rot, informed, sf[0], c_min)
        _knn(x, 1, np.inf, pos, kd, built, n, one_v, one_d)
        near, dist = one_v[0], one_d[0]
        if dist < 1e-9:
            continue
        f = min(1.0, step / dist)
        for k in range(3):
            x_new[k] = pos[near, k] + f * (x[k] - pos[near, k])
        # k-nearest RRT*: k(n) = k_rrt log n neighbours (capped), none farther than r_max.
        k_n = min(max_nb, max(1, math.ceil(k_rrt * math.log(n + 1))))
        m = _knn(x_new, k_n, r_max * r_max, pos, kd, built, n, cand, cand_d)
        present = False
        for j in range(m):
            present = present or cand[j] == near
        if not present:  # the vertex steered from is always a candidate parent
            cand[m] = near
            cand_d[m] = math.sqrt((x_new[0] - pos[near, 0]) ** 2 + (x_new[1] - pos[near, 1]) ** 2
                                  + (x_new[2] - pos[near, 2]) ** 2)
            m += 1
        # Choose the parent: candidates in order of cost to come, the first clear edge wins.
        via = np.empty(m)
        for j in range(m):
            via[j] = cost[cand[j]] + cand_d[j]
        order = np.argsort(via, kind="mergesort")
        best_j = -1
        checked = np.zeros(m, np.int8)  # 0 unknown, 1 clear, 2 blocked
        for j in order:
            ok = _clear(pos[cand[j]], x_new, obs, thr)
            checked[j] = 1 if ok else 2
            if ok:
                best_j = j
                break
        if best_j < 0:
            continue
        p = cand[best_j]
        pos[n] = x_new
        parent[n] = p
        cost[n] = via[best_j]
        sib[n] = first[p]
        first[p] = n
        first[n] = -1
        goal_edge[n] = -1.0
        si[0] = n + 1
        # Rewire: a neighbour cheaper through the new vertex (edge checked only then).
        for j in range(m):
            v = cand[j]
            if j == best_j or cost[n] + cand_d[j] >= cost[v] - 1e-12:
                continue
            if checked[j] == 0:
                checked[j] = 1 if _clear(pos[v], x_new, obs, thr) else 2
            if checked[j] == 1:
                _reparent(v, n, cost[n] + cand_d[j], tr, si, sf, stack)
                si[2] += 1
        g = math.sqrt((goal[0] - x_new[0]) ** 2 + (goal[1] - x_new[1]) ** 2
                      + (goal[2] - x_new[2]) ** 2)
        if g <= step and _clear(x_new, goal, obs, thr):
            goal_edge[n] = g
            if cost[n] + g < sf[0]:
                sf[0] = cost[n] + g
                si[1] = n
        # Record every improvement of the best solution (the last slot keeps the latest).
        if si[1] >= 0 and (si[6] == 0 or sf[0] < hist[1, si[6] - 1] - 1e-12):
            if si[7] < 0:
                si[7] = si[3]
            slot = min(si[6], hist.shape[1] - 1)
            hist[0, slot] = si[3]
            hist[1, slot] = sf[0]
            si[6] = slot + 1
    return _DONE


# ------------------------------------------------------------------------ planner


def _informed_frame(start: FloatArray, goal: FloatArray) -> tuple[FloatArray, FloatArray, float]:
    """Centre, rotation (columns: the focal axis first) and focal distance of the ellipsoids."""
    c_min = float(np.linalg.norm(goal - start))
    a1 = (goal - start) / max(c_min, 1e-300)
    e = np.eye(3)[int(np.argmin(np.abs(a1)))]  # the axis least aligned with a1
    a2 = e - np.dot(e, a1) * a1
    a2 /= np.linalg.norm(a2)
    return 0.5 * (start + goal), np.stack([a1, a2, np.cross(a1, a2)], axis=1), c_min


class _Tree:
    """The growable arrays of one search: positions, parents, costs, children lists (first
    child, next sibling) and goal edges (-1: the vertex does not see the goal)."""

    def __init__(self, root: FloatArray, capacity: int = 4096):
        self.pos = np.zeros((capacity, 3))
        self.parent = np.full(capacity, -1, np.int64)
        self.cost = np.zeros(capacity)
        self.first = np.full(capacity, -1, np.int64)
        self.sib = np.full(capacity, -1, np.int64)
        self.goal_edge = np.full(capacity, -1.0)
        self.pos[0] = root

    def grow(self) -> None:
        """Double the capacity (vertex indices stay valid)."""
        cap = len(self.parent)
        for name, fill in (("parent", -1), ("first", -1), ("sib", -1), ("goal_edge", -1.0),
                           ("cost", 0.0)):
            old = getattr(self, name)
            setattr(self, name, np.concatenate([old, np.full(cap, fill, old.dtype)]))
        self.pos = np.concatenate([self.pos, np.zeros((cap, 3))])

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        return (self.pos, self.parent, self.cost, self.first, self.sib, self.goal_edge)

    def path_to(self, i: int) -> FloatArray:
        idx = []
        while i >= 0:
            idx.append(i)
            i = int(self.parent[i])
        return self.pos[idx[::-1]].copy()


class RRTStarPlanner:
    """RRT* with informed sampling (see the module docstring)."""

    name = "rrtstar"
    closed_loop = False
    knowledge = ("full", "map")  # plans on the obstacle map

    def __init__(self, config: RRTStarConfig | None = None, **kwargs: float | int | None):
        self.config = config if config is not None else RRTStarConfig(**kwargs)  # type: ignore[arg-type]

    def _run(self, tree: _Tree, si: IntArray, sf: FloatArray, hist: FloatArray,
             rng: np.random.Generator, geo: FloatArray, vecs: FloatArray,
             checker: ClearanceChecker, time_budget: float | None, t0: float) -> float | None:
        """Call the compiled loop chunk by chunk until a budget ends; the first-solution time."""
        cfg = self.config
        kd = _kd_build(tree.pos, 0)
        first_time = 0.0 if si[1] >= 0 else None
        pools = (rng.random(_POOL_SIZE), rng.standard_normal(_POOL_SIZE))
        while True:
            # Short chunks until the first solution, so its time is measured finely.
            limit = si[3] + (_CHUNK if si[1] >= 0 else 16)
            if cfg.max_iterations is not None:
                limit = min(limit, cfg.max_iterations)
            status = _grow(tree.arrays, kd, si, sf, hist, pools, geo, vecs, checker.arrays,
                           limit, cfg.max_neighbours, cfg.informed)
            if first_time is None and si[1] >= 0:
                first_time = time.perf_counter() - t0  # to within one chunk (16 iterations)
            if status == _FULL:
                tree.grow()
            elif status == _POOL:  # fresh numbers from the same stream, cursors back to 0
                pools = (rng.random(_POOL_SIZE), rng.standard_normal(_POOL_SIZE))
                si[4] = si[5] = 0
            elif status == _REINDEX:  # the unindexed tail grew long: rebuild the k-d tree
                kd = _kd_build(tree.pos, int(si[0]))
                si[8] = si[0]
            elif status == _OPTIMAL:
                return first_time
            if cfg.max_iterations is not None and si[3] >= cfg.max_iterations:
                return first_time
            if time_budget is not None and time.perf_counter() - t0 >= time_budget:
                return first_time

    def plan(
        self, scene: Scene, *, seed: int | None = None, budget: float | None = None
    ) -> PlanResult:
        """Grow the tree until the iteration or time budget ends (``budget`` seconds overrides
        the config's time budget) and return the best path."""
        t0 = time.perf_counter()
        cfg = self.config
        if budget is not None and not budget > 0:
            raise ValueError(f"budget: must be > 0 s, got {budget}")
        time_budget = budget if budget is not None else cfg.time_budget_s
        rng = np.random.default_rng(seed)
        checker = ClearanceChecker(scene, cfg.d_safe)
        start, goal, size = scene.start_array, scene.goal_array, scene.size_array
        info: dict[str, object] = {"d_safe_mm": cfg.d_safe}
        if np.any(checker.point_clearance(np.stack([start, goal])) < cfg.d_safe):
            info["detail"] = f"start or goal closer than d_safe={cfg.d_safe} mm to a surface"
            return PlanResult(self.name, False, "no_path", start[None].copy(),
                              time.perf_counter() - t0, 1, 1, info)

        step = cfg.step_fraction * float(size.max())
        lo, hi = np.full(3, cfg.d_safe), size - cfg.d_safe
        # k-nearest RRT* (Karaman & Frazzoli): k(n) = k_rrt log n with k_rrt > e (1 + 1/d).
        k_rrt = cfg.gamma_factor * math.e * (1.0 + 1.0 / 3.0)
        centre, rot, c_min = _informed_frame(start, goal)
        threshold = cfg.d_safe * (1.0 + ClearanceChecker.EPS) + ClearanceChecker.EPS
        geo = np.array([step, k_rrt, 3.0 * step, cfg.goal_bias, threshold, c_min])
        vecs = np.vstack([lo, hi, goal, centre, rot])
        tree = _Tree(start)
        si = np.array([1, -1, 0, 0, 0, 0, 0, -1, 0], dtype=np.int64)
        sf = np.array([np.inf])
        hist = np.zeros((2, 4096))
        # The straight segment first: where it is clear it is the optimum.
        if checker.segments_clear(start[None], goal[None])[0]:
            tree.goal_edge[0] = c_min
            si[1], sf[0], si[6], si[7] = 0, c_min, 1, 0
            hist[:, 0] = (0, c_min)
        first_time = self._run(tree, si, sf, hist, rng, geo, vecs, checker, time_budget, t0)
        n = int(si[0])
        history = [(int(i), float(c)) for i, c in zip(hist[0, : si[6]], hist[1, : si[6]],
                                                        strict=True)]
        info.update(iterations=int(si[3]), rewires=int(si[2]), step_mm=step,
                    first_solution_time_s=first_time,
                    first_solution_iteration=int(si[7]) if si[7] >= 0 else None,
                    cost_history=history)
        if cfg.keep_tree:
            info["tree"] = TreeSnapshot(tree.pos[:n].copy(), tree.parent[:n].copy(),
                                        tree.cost[:n].copy())
        if si[1] < 0:
            info["detail"] = "no solution within the budget"
            return PlanResult(self.name, False, "no_path", start[None].copy(),
                              time.perf_counter() - t0, n, 1, info)
        raw = np.vstack([tree.path_to(int(si[1])), goal])
        info["tree_cost_mm"] = float(sf[0])
        path = smooth_path(raw, checker) if cfg.smooth else raw
        if not checker.path_ok(path):
            path = raw  # every edge was exact-checked; this is a guard, not a repair
        return PlanResult(self.name, True, "goal", path, time.perf_counter() - t0, n,
                          count_waypoints(path), info)


def warm_up() -> None:
    """Load (or compile) the RRT* kernels once, outside any timed planning."""
    from nanonav.world.scenes import Sphere

    scene = Scene((20.0,) * 3, (Sphere((10.0, 10.0, 10.0), 2.0),), (), (4.0, 4.0, 4.0),
                  (16.0, 16.0, 16.0))
    RRTStarPlanner(max_iterations=30, time_budget_s=None, smooth=False).plan(scene, seed=0)


@register_planner("rrtstar")
def make_rrt_star(**kwargs: float | int | None) -> RRTStarPlanner:
    """Registry factory: keyword arguments are :class:`RRTStarConfig` fields."""
    return RRTStarPlanner(**kwargs)
