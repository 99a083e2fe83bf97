"""The path tracker: how a geometric plan is flown (plan, then track).

Each physics step :class:`Tracker`

1. projects the robot onto the path (progress along it never goes backwards),
2. puts a carrot a short look-ahead further along the path (pure pursuit),
3. sets a desired velocity towards the carrot, at the speed a braking profile allows: the robot
   can only change each velocity component by ``dv`` per step, so it slows before sharp turns
   and tight arcs (a vertex's speed falls with the turn the path makes over the next
   ``curve_window_mm``, see :meth:`Reference.corner_speeds`) and a little before the goal,
4. evaluates all 27 candidate next velocities at once and takes the action whose velocity is
   closest to the desired one, among those that respect the drive limit, an error across the
   desired direction weighing ``cross_weight`` times one along it (sideways error lengthens the
   flown path, a speed error only slows it).

The tracker knows only the path, not the obstacles (a real tracker follows its reference), so
a path routed through an obstacle ends in ``collision``; a plan that takes too many steps or too
much energy to fly ends in ``timeout`` or ``energy``.

:class:`TrackerConfig` holds its settings, :class:`Reference` is a path prepared for tracking
(arc lengths and the braking profile) and :func:`velocity_cost` is the error it minimises, which
the navigators that steer with their own desired velocity (``sipp``, ``orca``) share.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanonav.world.physics import PhysicsParams, candidate_velocities
from nanonav.world.sensing import Percept, SensorSuite
from nanonav.world.validate import check_settings, flag, positive, whole

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of the tracking controller.

    Attributes:
        lookahead_mm: carrot distance ahead of the robot's projection on the path, mm. Short
            keeps the robot close to the path at corners (where plans graze ``d_safe``).
        corner_speed_floor: slowest corner speed, as a fraction of v_max (for a U-turn).
        goal_speed: speed allowed when passing the goal, fraction of v_max (the goal counts as
            soon as a step passes within ``goal_radius``, so the robot need not stop).
        brake_factor: share of the best-case deceleration (``dv`` per step along one axis) the
            braking profile plans with; below 1 leaves a margin.
        allow_infeasible: also consider actions whose velocity exceeds the drive limit (they are
            clipped to v_max and lower the feasible fraction). Off: the tracker never asks the
            drive for more than it can give.
        window: path segments searched ahead of the current one when projecting the robot.
        cross_weight: weight of the velocity error across the desired direction relative to the
            error along it (above 1: hold the direction, let the speed give).
        curve_window_mm: path length over which turns add up when setting a vertex's speed.
        compensate_flow: pick the action whose *ground* velocity (command plus the flow the
            robot measures at its own position, ``Simulator.flow_at``) is closest to the
            desired one, i.e. command = desired ground velocity minus the measured drift,
            within the drive limit. Off (default, the registered ``astar``): the command is
            the desired velocity and the flow is felt, not corrected (``astar-ff`` turns it on).
    """

    lookahead_mm: float = positive(1.0)
    corner_speed_floor: float = positive(0.2)
    goal_speed: float = positive(0.6)
    brake_factor: float = positive(0.8)
    allow_infeasible: bool = flag(False)
    window: int = whole(4, low=1)
    cross_weight: float = positive(4.0)
    curve_window_mm: float = positive(2.0)
    compensate_flow: bool = flag(False)

    def __post_init__(self) -> None:
        check_settings(self, "TrackerConfig.")


class Reference:
    """A polyline prepared for tracking: segments, arc lengths and a speed-limit profile."""

    def __init__(self, path: FloatArray, v_max: float, accel: float, cfg: TrackerConfig):
        keep = np.ones(len(path), dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=-1) > 1e-12
        self.pts = path[keep]
        seg = np.diff(self.pts, axis=0)
        self.seg = seg
        self.seg_len = np.linalg.norm(seg, axis=-1)
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])  # arc length at vertices
        self.total = float(self.cum[-1])
        vc = np.full(len(self.pts), v_max)
        if len(self.pts) > 2:
            vc[1:-1] = self.corner_speeds(seg / self.seg_len[:, None], v_max, accel, cfg)
        vc[-1] = min(v_max, cfg.goal_speed * v_max)
        self.vertex_speed = vc
        self.accel = accel
        self.v_max = v_max

    def corner_speeds(
        self, u: FloatArray, v_max: float, accel: float, cfg: TrackerConfig
    ) -> FloatArray:
        """Speed allowed at each interior vertex, from the turn the path makes within
        ``curve_window_mm`` after it (a dense polyline around an obstacle turns a little at each
        of many vertices; what matters is the turn over the distance the robot needs to follow
        it). Two limits, the lower wins: the corner rule ``(1 + cos turn) / 2`` of v_max
        (straight on: v_max; 90 degrees: half; a U-turn: the floor), and the arc rule
        ``sqrt(accel R)`` for the arc radius ``R = window / turn`` (the velocity can only turn
        by about ``dv`` per step).
        """
        n_in = len(u) - 1
        out = np.empty(n_in)
        ends = np.searchsorted(self.cum, self.cum[1:-1] + cfg.curve_window_mm, side="right")
        for i in range(n_in):  # vertex i + 1: incoming u[i], outgoing u[i + 1 ..]
            j_end = max(int(ends[i]) - 1, i + 2)
            cos_turn = float(np.clip((u[i + 1 : j_end] @ u[i]).min(), -1.0, 1.0))
            turn = math.acos(cos_turn)
            span = max(self.cum[min(j_end, len(self.cum) - 1)] - self.cum[i + 1], 1e-9)
            arc = math.sqrt(accel * span / turn) if turn > 1e-9 else math.inf
            out[i] = min(v_max * max((1.0 + cos_turn) / 2.0, cfg.corner_speed_floor), arc)
        return np.maximum(out, cfg.corner_speed_floor * v_max)

    def project(self, p: FloatArray, seg_index: int, window: int) -> tuple[int, float]:
        """Nearest point of segments ``seg_index .. seg_index + window`` to ``p``:
        (segment index, arc length)."""
        n = len(self.seg)
        if n == 0:
            return 0, 0.0
        hi = min(n, seg_index + window + 1)
        a = self.pts[seg_index:hi]
        d = self.seg[seg_index:hi]
        t = np.clip(np.einsum("ik,ik->i", p - a, d) / self.seg_len[seg_index:hi] ** 2, 0.0, 1.0)
        dist = np.linalg.norm(a + t[:, None] * d - p, axis=-1)
        j = int(np.argmin(dist))
        return seg_index + j, float(self.cum[seg_index + j] + t[j] * self.seg_len[seg_index + j])

    def point_at(self, s: float) -> FloatArray:
        """The path point at arc length ``s`` (clamped to the ends)."""
        if s >= self.total or len(self.seg) == 0:
            return self.pts[-1]
        i = int(np.searchsorted(self.cum, s, side="right") - 1)
        t = (s - self.cum[i]) / self.seg_len[i]
        return self.pts[i] + t * self.seg[i]

    def speed_limit(self, s: float) -> float:
        """Fastest speed at arc length ``s`` from which every later vertex can still be reached
        at its own speed limit, braking at ``accel``: min_j sqrt(v_j^2 + 2 a (s_j - s))."""
        ahead = self.cum > s
        if not np.any(ahead):
            return float(self.vertex_speed[-1])
        d = self.cum[ahead] - s
        v = np.sqrt(self.vertex_speed[ahead] ** 2 + 2.0 * self.accel * d)
        return float(min(self.v_max, v.min()))


def velocity_cost(cand: FloatArray, v_des: FloatArray, cross_weight: float) -> FloatArray:
    """Squared error of each candidate velocity to the desired one, the part across the desired
    direction weighted ``cross_weight`` times the part along it: sideways error is what makes a
    flown path longer than its plan, a speed error only makes it slower."""
    speed = float(np.linalg.norm(v_des))
    err = cand - v_des
    if speed < 1e-12:
        return np.sum(err**2, axis=-1)
    u = v_des / speed
    along = err @ u
    across2 = np.maximum(np.sum(err**2, axis=-1) - along**2, 0.0)
    return along**2 + cross_weight * across2


class Tracker:
    """The path tracker as a controller: one reference path per robot (see the module
    docstring). ``paths[k]`` is robot ``k``'s plan (``(n, 3)`` mm; it is prefixed with the
    start when it does not begin there)."""

    timed = False  # tracking is execution, not planning
    decision_interval = 1

    def __init__(self, paths: Sequence[ArrayLike | None], starts: FloatArray,
                 physics: PhysicsParams, config: TrackerConfig | None = None) -> None:
        self.config = cfg = config if config is not None else TrackerConfig()
        self.physics = physics
        self.senses = SensorSuite(drift=cfg.compensate_flow)
        accel = cfg.brake_factor * physics.dv / physics.dt
        self.refs: list[Reference | None] = []
        for path, start in zip(paths, starts, strict=True):
            if path is None:
                self.refs.append(None)
                continue
            p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
            if len(p) == 0 or not np.allclose(p[0], start):
                p = np.vstack([start, p])  # the robot is at the start whatever the plan
            self.refs.append(Reference(p, physics.v_max, accel, cfg))
        self.seg_index = np.zeros(len(self.refs), dtype=np.int64)
        self.s_done = np.zeros(len(self.refs))

    def act(self, percept: Percept) -> NDArray[np.int64]:
        cfg, params = self.config, self.physics
        actions = np.empty(len(percept.rows), dtype=np.int64)
        cand, ok = candidate_velocities(percept.velocity, params)
        drift = percept.drift if cfg.compensate_flow else None
        if drift is not None:  # compare ground velocities: command + measured drift
            cand = cand + drift[:, None, :]
        desired = self.desired(percept, drift)
        for k in range(len(percept.rows)):
            cost = velocity_cost(cand[k], desired[k], cfg.cross_weight)
            if not cfg.allow_infeasible:
                cost = np.where(ok[k], cost, np.inf)
            actions[k] = int(np.argmin(cost))
        return actions

    def desired(self, percept: Percept, drift: FloatArray | None = None) -> FloatArray:
        """Each robot's desired (ground) velocity, ``(len(percept.rows), 3)`` mm/s: towards its
        carrot at the braking profile's speed (steps 1-3 of the module docstring; ``drift``:
        the flow measured at each robot, which a current along the path adds to). Advances
        each robot's progress along its path."""
        cfg, params = self.config, self.physics
        rows = percept.rows
        out = np.empty((len(rows), 3))
        for k, i in enumerate(rows):
            ref = self.refs[i]
            assert ref is not None, "a robot without a plan does not fly"
            p = percept.position[k]
            self.seg_index[i], s = ref.project(p, int(self.seg_index[i]), cfg.window)
            # Progress is monotone: noise never winds the carrot back.
            s_done = self.s_done[i] = max(self.s_done[i], s)
            carrot = ref.point_at(s_done + cfg.lookahead_mm)
            to_carrot = carrot - p
            dist = float(np.linalg.norm(to_carrot))
            speed = ref.speed_limit(s_done)
            if drift is not None and dist > 1e-12:
                # A current along the path adds to the ground speed (the drive stays on along
                # the path, as replan's travel-time costs assume).
                speed += max(0.0, float(drift[k] @ to_carrot) / dist)
            # Do not overshoot the carrot within one step when it is the path's end.
            if s_done + cfg.lookahead_mm >= ref.total:
                speed = min(speed, dist / params.dt)
            out[k] = to_carrot / dist * speed if dist > 1e-12 else np.zeros(3)
        return out

    def info(self, k: int) -> dict[str, Any]:
        return {}

    def retarget(self, i: int, path: ArrayLike) -> None:
        """Give robot ``i`` a new reference path (a replanning navigator's new plan, ``(n, 3)``
        mm from the robot's position); tracking restarts at its beginning."""
        p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
        cfg, physics = self.config, self.physics
        self.refs[i] = Reference(p, physics.v_max, cfg.brake_factor * physics.dv / physics.dt,
                                  cfg)
        self.seg_index[i] = 0
        self.s_done[i] = 0.0
