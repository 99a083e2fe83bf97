"""How a trained Q-network's values become actions when it plans: two optional rules.

**Near-greedy goal tie-break** (``tolerance``, reward units). The shaped reward pays progress
as a potential difference, so two actions that differ only in how directly they head for the
goal differ in Q by a few hundredths of a unit: less than the network's own error. Taking the
plain argmax then follows whichever of them the error favours, and the flown paths wander
(1.22-1.29 x A*'s executed length at 100 mm with the shipped IDQN). The tie-break treats every
action whose Q-value is within ``tolerance`` of the best as equally good and, among those,
takes the one whose decision (predicted noise-free from the observed velocity) ends nearest
the goal. It reads only the observation (goal-relative position and velocity); where the Q-gaps
are large (an obstacle ahead) the network's choice stands. ``tolerance = 0`` is the plain
greedy policy. The default was chosen on validation scenes (see ``TOLERANCE_DEFAULT``).

**Collision shield** (:class:`Shield`): a one-decision look-ahead that keeps the robot able
to stop before any obstacle; it replaces an unsafe choice by the best safe one.

Both are vectorised over the robots that need a decision; the per-robot look-aheads are
compiled (numba) and tested equal to the NumPy references kept here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit
from numpy.typing import NDArray

from nanonav.world.geometry import pack_obstacles
from nanonav.world.kernels import clamp_command
from nanonav.world.physics import N_ACTIONS, PhysicsParams, clamp_velocity
from nanonav.world.scenes import Scene
from nanonav.world.simulator import SensedMovers

#: Q tolerance of the registered planners (reward units). On 100 validation scenes per setting
#: (shipped IDQN, shield on) 0 / 0.05 / 0.2 / 0.5 gave executed paths of 1.23 / 1.16 / 1.09 /
#: 1.14 x A*'s on simple rect 100 mm and 1.28 / 1.19 / 1.12 / 1.14 on difficult mixed 100 mm;
#: success was 100% at all but 0.5 (99%).
TOLERANCE_DEFAULT = 0.2
#: Q tolerance of the guided navigators' route tie-break (:func:`prefer_route`). On 40
#: validation scenes per setting (shield on) 0 / 0.1 / 0.2 / 0.5 gave flown paths of
#: 1.18 / 1.08 / 1.06 / 1.04 x A*'s (gdqn, difficult mixed 100 mm) and 1.50 / 1.07 / 1.04 /
#: 1.03 (gidqn), 1.39 / 1.19 / 1.14 / 1.07 and 1.59 / 1.18 / 1.09 / 1.04 at 50 mm, mazes and
#: traps alike, all at 100% success. Under three gates it cost gdqn 63 -> 40% (30 validation
#: scenes), hence the rule that it applies only while no mover is in sensing range (67%).
ROUTE_TOLERANCE = 0.5
#: The registered planners fly with the shield on.
SHIELD_DEFAULT = True

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------- goal tie-break
def displacement_after(vel: FloatArray, params: PhysicsParams, interval: int) -> FloatArray:
    """``(M, 27, 3)``: where each action takes a robot (mm, relative to where it is) when
    repeated for ``interval`` physics steps, noise-free, from velocities ``vel`` ``(M, 3)``
    (mm/s)."""
    v = np.repeat(np.asarray(vel, np.float64)[:, None, :], N_ACTIONS, axis=1)
    moved = np.zeros_like(v)
    deltas = params.action_deltas()[None]
    for _ in range(interval):
        v, _ = clamp_velocity(v + deltas, params.v_max)
        moved = moved + v * params.dt
    return moved


def goal_distance_after(rel: FloatArray, vel: FloatArray, params: PhysicsParams,
                        interval: int) -> FloatArray:
    """``(M, 27)``: distance to the goal (mm) after repeating each action for ``interval``
    physics steps, noise-free, from goal offsets ``rel = g - p`` and velocities ``vel``
    (``(M, 3)``, mm and mm/s). NumPy reference of the compiled :func:`prefer_goal`."""
    d = np.asarray(rel, np.float64)[:, None, :] - displacement_after(vel, params, interval)
    return np.linalg.norm(d, axis=-1)


def prefer_route(q: NDArray[np.floating], cost_after: FloatArray,
                 tolerance: float) -> FloatArray:
    """The guided navigators' tie-break: like :func:`prefer_goal`, but the candidates within
    ``tolerance`` of the best Q rank by the cost to go around obstacles where each decision
    ends (``cost_after`` ``(M, 27)`` mm, inf where the field has no value), lowest first, so
    the tie-break follows the route, not the straight line into a wall."""
    q = np.asarray(q, np.float64)
    top = q.max(axis=1, keepdims=True)
    rank = top + 1.0 + 1.0 / (1.0 + np.asarray(cost_after, np.float64))  # inf ranks last
    return np.where(q >= top - tolerance, rank, q)


@njit(cache=True)
def _prefer_goal(q, rel, vel, deltas, interval, v_max, dt, tolerance):  # pragma: no cover
    m, a = q.shape
    out = np.empty((m, a))
    for i in range(m):
        top = -np.inf
        for k in range(a):
            top = max(top, q[i, k])
        for k in range(a):
            if q[i, k] < top - tolerance:
                out[i, k] = q[i, k]
                continue
            v0, v1, v2 = vel[i, 0], vel[i, 1], vel[i, 2]
            d0, d1, d2 = rel[i, 0], rel[i, 1], rel[i, 2]
            for _ in range(interval):
                v0, v1, v2, _ = clamp_command(v0 + deltas[k, 0], v1 + deltas[k, 1],
                                              v2 + deltas[k, 2], v_max)
                d0 -= v0 * dt
                d1 -= v1 * dt
                d2 -= v2 * dt
            # Candidates rank above every other action, nearest the goal first.
            out[i, k] = top + 1.0 + 1.0 / (1.0 + math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
    return out


def prefer_goal(q: NDArray[np.floating], rel: FloatArray, vel: FloatArray,
                params: PhysicsParams, interval: int, tolerance: float) -> FloatArray:
    """Preferences ``(M, 27)`` whose argmax is the tie-broken action: actions within
    ``tolerance`` of the best Q rank first, nearest the goal after the decision first; the
    others keep their Q-values (so a shield falling back down the order still follows Q)."""
    return _prefer_goal(np.ascontiguousarray(q, np.float64), np.ascontiguousarray(rel, np.float64),
                        np.ascontiguousarray(vel, np.float64),
                        np.ascontiguousarray(params.action_deltas()), int(interval),
                        float(params.v_max), float(params.dt), float(tolerance))


# --------------------------------------------------------------------- shield
def _no_movers(n: int) -> SensedMovers:
    return SensedMovers(np.zeros((n, 0, 3)), np.zeros((n, 0)), np.zeros((n, 0, 3)))


def _take(movers: SensedMovers, rows: np.ndarray) -> SensedMovers:
    return SensedMovers(movers.centers[rows], movers.radii[rows], movers.velocity[rows])


class Shield:
    """One-decision look-ahead that keeps the robot able to stop before any obstacle.

    An action is *safe* when the decision's physics steps (predicted noise-free: the
    Brownian displacement is about 4e-3 mm per step), followed by the fastest braking
    sequence (each velocity axis pushed towards zero), keep every predicted point half a
    step's length plus ``margin`` from every obstacle and wall (so the segments between the
    points are clear too). The preferred action is kept when safe; otherwise the safe action
    ranked highest replaces it (none safe: the action with the most clearance to spare). The
    braking model is idealised (a real decision repeats one action, so the robot cannot
    always stop exactly), so the shield makes collisions rare, not impossible.
    Only robots whose sensed clearance is within the look-ahead's reach (about 9 mm, well
    inside the 20 mm sensing range) are checked: it uses what a perfect range sensor would
    report, not the map beyond it.
    """

    def __init__(self, scenes: Sequence[Scene], physics: PhysicsParams, interval: int,
                 sensing_range_mm: float, margin: float = 0.05) -> None:
        self.sensing_range = float(sensing_range_mm)
        obs = pack_obstacles([s.obstacles() for s in scenes])
        self.centers, self.radii = obs.centers, obs.radii
        self.box_min, self.box_max = obs.box_min, obs.box_max
        self.size = np.stack([s.size_array for s in scenes])
        self.physics, self.interval, self.margin = physics, interval, margin
        self.brake = math.ceil(physics.v_max / physics.dv)
        self.reach = (interval + self.brake) * physics.v_max * physics.dt + margin  # mm
        self.deltas = np.ascontiguousarray(physics.action_deltas())

    def choose(self, rows: np.ndarray, pos: FloatArray, vel: FloatArray, prefs: np.ndarray,
               sensed: FloatArray | None = None, drift: FloatArray | None = None,
               movers: SensedMovers | None = None) -> tuple[np.ndarray, int]:
        """Actions for the robots of scenes ``rows`` at ``pos`` (mm) with velocity ``vel``
        (mm/s), given their preferences ``prefs`` ``(M, 27)`` (Q-values or
        :func:`prefer_goal`'s), and how many preferred choices were replaced. ``sensed`` is
        each robot's sensed clearance (mm): robots beyond the look-ahead's reach are not
        checked (None: check all). ``drift`` ``(M, 3)`` mm/s: the flow each robot measures
        where it is, added to every predicted step (None: still water). ``movers``: the movers
        each robot senses, predicted to keep their sensed velocity over the look-ahead
        (None: static obstacles only)."""
        drift = np.zeros_like(np.asarray(pos, np.float64)) if drift is None else drift
        movers = movers if movers is not None else _no_movers(len(pos))
        actions = prefs.argmax(axis=1)
        self.replaced = rows[:0]  # the scenes (of ``rows``) whose choice was replaced
        near = (np.arange(len(rows)) if sensed is None
                else np.flatnonzero(np.asarray(sensed) < self.reach))
        if len(near) == 0:
            return actions, 0
        idx = rows[near]
        ok = self.slack(idx, pos[near], vel[near], actions[near][:, None],
                        drift[near], _take(movers, near))[:, 0] > 0.0
        bad = np.flatnonzero(~ok)
        if len(bad) == 0:
            return actions, 0
        b = near[bad]  # preferred action unsafe: look at all 27
        all_a = np.broadcast_to(np.arange(N_ACTIONS), (len(b), N_ACTIONS))
        slack = self.slack(rows[b], pos[b], vel[b], all_a, drift[b], _take(movers, b))
        safe = slack > 0.0
        # The best safe action by preference; with none safe, the one farthest from harm.
        pick = np.where(safe.any(axis=1), np.where(safe, prefs[b], -np.inf).argmax(axis=1),
                        slack.argmax(axis=1))
        actions[b] = pick
        self.replaced = rows[b]
        return actions, len(b)

    def slack(self, idx: np.ndarray, pos: np.ndarray, vel: np.ndarray,
              acts: np.ndarray, drift: np.ndarray | None = None,
              movers: SensedMovers | None = None) -> FloatArray:
        """``(M, A)``: the smallest clearance to spare (mm) along each action's look-ahead
        (> 0: safe), for robots of scenes ``idx`` at ``pos`` with velocity ``vel`` in a
        constant ``drift`` (mm/s; None: none), among static obstacles and ``movers`` going on
        at their sensed velocity (None: none)."""
        ph = self.physics
        drift = np.zeros((len(pos), 3)) if drift is None else drift
        movers = movers if movers is not None else _no_movers(len(pos))
        return _slack(np.asarray(idx, np.int64), np.ascontiguousarray(pos, np.float64),
                      np.ascontiguousarray(vel, np.float64), np.ascontiguousarray(acts, np.int64),
                      np.ascontiguousarray(drift, np.float64),
                      np.ascontiguousarray(movers.centers, np.float64),
                      np.ascontiguousarray(movers.radii, np.float64),
                      np.ascontiguousarray(movers.velocity, np.float64),
                      self.centers, self.radii, self.box_min, self.box_max, self.size,
                      self.deltas, self.interval, self.brake, float(ph.v_max), float(ph.dv),
                      float(ph.dt), float(self.margin))

    def slack_reference(self, idx: np.ndarray, pos: np.ndarray, vel: np.ndarray,
                        acts: np.ndarray, drift: np.ndarray | None = None,
                        movers: SensedMovers | None = None) -> FloatArray:
        """NumPy reference of :meth:`slack` (same values; kept for the tests)."""
        ph = self.physics
        u = np.zeros((len(pos), 1, 3)) if drift is None else np.asarray(drift)[:, None, :]
        movers = movers if movers is not None else _no_movers(len(pos))
        v = np.repeat(vel[:, None, :], acts.shape[1], axis=1)
        p = np.repeat(pos[:, None, :], acts.shape[1], axis=1)
        delta = self.deltas[acts]
        slack = np.full(acts.shape, np.inf)
        c, r = self.centers[idx][:, None], self.radii[idx][:, None]
        lo, hi = self.box_min[idx][:, None], self.box_max[idx][:, None]
        size = self.size[idx][:, None]
        for k in range(self.interval + self.brake):
            dv = delta if k < self.interval else -np.sign(v) * np.minimum(np.abs(v), ph.dv)
            v, _ = clamp_velocity(v + dv, ph.v_max)
            p = p + (v + u) * ph.dt
            need = 0.5 * np.linalg.norm(v, axis=-1) * ph.dt + self.margin
            pp = p[:, :, None, :]  # (M, A, 1, 3) against (M, 1, S, 3)
            d = np.linalg.norm(pp - c, axis=-1) - r
            gap = np.maximum(np.maximum(lo - pp, pp - hi), 0.0)
            d = np.minimum(d.min(axis=-1, initial=np.inf),
                           np.linalg.norm(gap, axis=-1).min(axis=-1, initial=np.inf))
            mc = movers.centers + movers.velocity * ((k + 1) * ph.dt)  # (M, K, 3)
            dm = np.linalg.norm(pp - mc[:, None], axis=-1) - movers.radii[:, None]
            d = np.minimum(d, dm.min(axis=-1, initial=np.inf))
            wall = np.minimum(p, size - p).min(axis=-1)
            slack = np.minimum(slack, np.minimum(d, wall) - need)
        return slack


@njit(cache=True)
def _slack(idx, pos, vel, acts, drift, m_centers, m_radii, m_vel, centers, radii, bmin, bmax,
           size, deltas, interval, brake, v_max, dv, dt,
           margin):  # pragma: no cover  (compiled; tested against the reference)
    m, a = acts.shape
    n_s, n_b = centers.shape[1], bmin.shape[1]
    out = np.full((m, a), np.inf)
    p = np.empty(3)
    v = np.empty(3)
    for i in range(m):
        si = idx[i]
        for k in range(a):
            act = acts[i, k]
            for ax in range(3):
                p[ax] = pos[i, ax]
                v[ax] = vel[i, ax]
            best = np.inf
            for step in range(interval + brake):
                for ax in range(3):
                    if step < interval:
                        v[ax] += deltas[act, ax]
                    else:  # brake: each axis towards zero by at most dv
                        v[ax] -= math.copysign(min(abs(v[ax]), dv), v[ax]) if v[ax] != 0.0 else 0.0
                v[0], v[1], v[2], _ = clamp_command(v[0], v[1], v[2], v_max)
                for ax in range(3):
                    p[ax] += (v[ax] + drift[i, ax]) * dt
                need = 0.5 * math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * dt + margin
                d = np.inf
                for j in range(n_s):
                    e0 = p[0] - centers[si, j, 0]
                    e1 = p[1] - centers[si, j, 1]
                    e2 = p[2] - centers[si, j, 2]
                    d = min(d, math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) - radii[si, j])
                for j in range(n_b):
                    g2 = 0.0
                    for ax in range(3):
                        g = max(bmin[si, j, ax] - p[ax], p[ax] - bmax[si, j, ax], 0.0)
                        g2 += g * g
                    d = min(d, math.sqrt(g2))
                for ax in range(3):
                    d = min(d, p[ax], size[si, ax] - p[ax])
                t = (step + 1) * dt
                for j in range(m_radii.shape[1]):
                    e0 = p[0] - m_centers[i, j, 0] - m_vel[i, j, 0] * t
                    e1 = p[1] - m_centers[i, j, 1] - m_vel[i, j, 1] * t
                    e2 = p[2] - m_centers[i, j, 2] - m_vel[i, j, 2] * t
                    d = min(d, math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) - m_radii[i, j])
                best = min(best, d - need)
            out[i, k] = best
    return out
