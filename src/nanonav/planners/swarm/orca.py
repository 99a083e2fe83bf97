"""``orca``: each robot's A* path, with optimal reciprocal collision avoidance between robots.

**ORCA** (van den Berg, Guy, Lin and Manocha, "Reciprocal n-body collision avoidance", ISRR
2009/2011). For robots A and B at relative position ``p = p_B - p_A`` with relative velocity
``v = v_A - v_B`` and combined radius ``R``, the velocity obstacle for a time horizon ``tau``
is the cone from the origin round the sphere of radius ``R / tau`` centred at ``p / tau``,
truncated by that sphere: the relative velocities that bring the centres within ``R`` before
``tau``. ``u`` is the smallest change of ``v`` that takes it to the obstacle's boundary and
``n`` the boundary's outward normal there. A takes half the responsibility: its permitted
velocities are the half-space ``(v' - (v_A + u / 2)) . n >= 0`` (and B's the mirror image).
The published properties, tested here: the half-spaces of A and B are mirror images
(``u_B = -u_A``, ``n_B = -n_A``); a pair not on collision course keeps its current velocities;
and any velocities chosen inside both half-spaces keep the pair at least ``R`` apart for
``tau``. A pair already closer than ``R`` gets the half-space that separates it within one
time step ``dt``.

**Here** the robot's velocity can only change by ``dv`` per axis per physics step (27
actions), so there is no linear program: each decision the robot takes, among its 27 next
velocities, those inside every half-space of the neighbours (the swarm-mates its sensors see,
their centres within the sensing range), the one the path tracker would choose (closest to its
desired velocity); when none is inside them all, the one with the smallest worst violation. A
desired velocity that is not itself permitted is first turned a little to the robot's right of
the nearest conflicting neighbour (``side_step``): without it a pair meeting exactly head-on
brakes to a standstill and waits there, ORCA's known symmetric deadlock. Then, as ORCA's linear
program does, the robot aims at the permitted velocity nearest that preferred one
(:func:`project_into`), not at the preferred velocity itself: aiming at it, a pair that had
stopped at contact distance with its preferred velocities pointing at each other stays stopped,
since every permitted next velocity moves sideways or away and standing still is closer. The
half-spaces know the robots only, so while a robot avoids others, a next velocity that would
end the step nearer an obstacle or wall than ``obstacle_margin_mm`` plus the distance it needs
to stop is not permitted while another is (turning away from a robot can steer it into an
obstacle). ``R = 2 robot_radius + margin_mm``. No library is used: the package index reachable
here has no ``rvo2``, ``pyrvo2``, ``rvo2-3d`` or ``pyorca`` (looked up), and with 27 actions no
linear program is needed; the half-space construction is written here from the paper.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanonav.planners.api import PlanResult
from nanonav.planners.geometric.astar import AStarConfig, AStarPlanner
from nanonav.planners.registry import GEOMETRIC_KNOWLEDGE, NavigatorInfo, registered
from nanonav.planners.tracker import Tracker, velocity_cost
from nanonav.world.geometry import clearance
from nanonav.world.physics import PhysicsParams, candidate_velocities
from nanonav.world.scenes import Scene
from nanonav.world.sensing import Percept
from nanonav.world.validate import check_settings, nonnegative, positive

FloatArray = NDArray[np.float64]


def orca_half_spaces(p_a: ArrayLike, v_a: ArrayLike, p_b: ArrayLike, v_b: ArrayLike,
                     radius: float, tau: float, dt: float) -> tuple[FloatArray, FloatArray]:
    """ORCA half-spaces of robots A against robots B (``(..., 3)`` positions in mm and
    velocities in mm/s; ``radius`` the combined radius R, mm; ``tau`` the horizon and ``dt``
    the time step, s): ``(point, normal)``, each ``(..., 3)``; A's velocity ``v'`` is permitted
    when ``(v' - point) . normal >= 0``."""
    pa, va = np.asarray(p_a, dtype=np.float64), np.asarray(v_a, dtype=np.float64)
    pb, vb = np.asarray(p_b, dtype=np.float64), np.asarray(v_b, dtype=np.float64)
    p = pb - pa
    v = va - vb
    p, v = np.broadcast_arrays(p, v)
    dist2 = np.sum(p * p, axis=-1)
    r2 = radius * radius
    apart = dist2 > r2
    # Apart: the obstacle of horizon tau. Closer than R: separate within one time step.
    t_inv = np.where(apart, 1.0 / tau, 1.0 / dt)
    w = v - p * t_inv[..., None]
    w2 = np.sum(w * w, axis=-1)
    wp = np.sum(w * p, axis=-1)
    on_cap = ~apart | ((wp < 0.0) & (wp * wp > r2 * w2))
    w_len = np.sqrt(w2)
    # Degenerate directions (w or ww zero) fall back on choices odd in p, so that A's and B's
    # half-spaces stay mirror images: straight away from B, or across the line of centres.
    away = -p / np.sqrt(np.where(dist2 > 0.0, dist2, 1.0))[..., None]
    unit_w = np.where((w_len > 0.0)[..., None], w / np.where(w_len > 0.0, w_len, 1.0)[..., None],
                      away)
    u_cap = (radius * t_inv - w_len)[..., None] * unit_w
    # The cone's side, in the plane of p and v: the side's outward normal there is
    # cos(alpha) e_r - sin(alpha) p_hat (e_r: v's direction across the axis, sin(alpha) =
    # R / |p|), and v's signed distance to the side is v . n. Computed this way, not as
    # v - t p from the tangency quadratic, which cancels catastrophically near the axis.
    p_hat = -away
    across_v = v - np.sum(v * p_hat, axis=-1)[..., None] * p_hat
    a_len = np.linalg.norm(across_v, axis=-1)
    axis = np.eye(3)[np.argmin(np.abs(p), axis=-1)]
    spare = np.cross(p, axis)  # on the axis every side direction is nearest: any one, odd in p
    spare = spare / np.maximum(np.linalg.norm(spare, axis=-1), 1e-300)[..., None]
    tiny = a_len <= 1e-12 * np.maximum(np.linalg.norm(v, axis=-1), 1e-300)
    e_r = np.where(tiny[..., None], spare,
                   across_v / np.where(tiny, 1.0, a_len)[..., None])
    sin_a = radius / np.sqrt(np.where(apart, dist2, 1.0))
    unit_ww = np.sqrt(np.maximum(1.0 - sin_a**2, 0.0))[..., None] * e_r - sin_a[..., None] * p_hat
    u_side = -np.sum(v * unit_ww, axis=-1)[..., None] * unit_ww
    u = np.where(on_cap[..., None], u_cap, u_side)
    normal = np.where(on_cap[..., None], unit_w, unit_ww)
    return va + 0.5 * u, normal


@dataclass(frozen=True)
class OrcaConfig:
    """Settings of ``orca``.

    Attributes:
        tau_s: time horizon of the velocity obstacles, s (longer: earlier, gentler turns).
        margin_mm: clearance kept beyond contact, mm (the combined radius is 2 robot_radius
            plus this).
        side_step: when the desired velocity is not permitted, the share of its speed added
            to it sideways, to the robot's right of the nearest conflicting neighbour (right
            of ``p x z``, or ``p x x`` for a neighbour nearly above or below): two robots
            meeting head-on step to opposite sides instead of braking to a standstill, the
            symmetric deadlock ORCA is known for. 0: off.
        obstacle_margin_mm: while avoiding a robot, a next velocity whose one-step end point
            comes closer than this to an obstacle or wall (or closer than the robot is now,
            when it is nearer already) is not permitted while another is: the half-spaces
            know the robots only, and turning away from one must not turn into an obstacle,
            mm.
    """

    tau_s: float = positive(10.0)
    margin_mm: float = positive(1.0)
    side_step: float = nonnegative(0.5)
    obstacle_margin_mm: float = positive(1.0)

    def __post_init__(self) -> None:
        check_settings(self)


def project_into(v: FloatArray, point: FloatArray, normal: FloatArray, passes: int = 4
                 ) -> FloatArray:
    """The velocity nearest ``v`` inside the half-spaces ``(v' - point[j]) . normal[j] >= 0``
    (unit normals), by cyclic projection onto each violated one (exact for one half-space,
    ``passes`` rounds otherwise: ORCA's linear program without its solver)."""
    out = np.array(v, dtype=np.float64)
    for _ in range(passes):
        moved = False
        for pt, n in zip(point, normal, strict=True):
            gap = float((out - pt) @ n)
            if gap < 0.0:
                out = out - gap * n
                moved = True
        if not moved:
            break
    return out


def right_of(p: FloatArray) -> FloatArray:
    """A unit vector across ``p`` (``p x z``, or ``p x x`` when ``p`` is nearly along z); odd
    in ``p``, so two robots facing each other get opposite sides."""
    n = float(np.linalg.norm(p))
    if n == 0.0:
        return np.zeros(3)
    up = np.array([0.0, 0.0, 1.0]) if abs(p[2]) < 0.9 * n else np.array([1.0, 0.0, 0.0])
    side = np.cross(p, up)
    return side / np.linalg.norm(side)


class OrcaController:
    """The path tracker's choice, restricted to the ORCA-permitted next velocities (module
    docstring)."""

    timed = True  # the avoidance is the navigator's decision
    decision_interval = 1

    def __init__(self, tracker: Tracker, config: OrcaConfig) -> None:
        self.tracker = tracker
        self.config = config
        self.physics: PhysicsParams = tracker.physics
        self.senses = replace(tracker.senses, robots=True)
        n = len(tracker.refs)
        self.constrained = np.zeros(n, dtype=np.int64)  # decisions with a neighbour near
        self.violated = np.zeros(n, dtype=np.int64)  # decisions with no permitted velocity

    def act(self, percept: Percept) -> NDArray[np.int64]:
        cfg, params, tcfg = self.config, self.physics, self.tracker.config
        rows = percept.rows
        cand, ok = candidate_velocities(percept.velocity, params)
        drift = percept.drift if tcfg.compensate_flow else None
        if drift is not None:
            cand = cand + drift[:, None, :]
        desired = self.tracker.desired(percept, drift)
        pos, vel = percept.position, percept.velocity
        sensed = percept.robots
        assert sensed is not None
        radius = 2.0 * percept.robot_radius + cfg.margin_mm
        reach = percept.sensing.range_mm
        actions = np.empty(len(rows), dtype=np.int64)
        for k, i in enumerate(rows):
            cost = velocity_cost(cand[k], desired[k], tcfg.cross_weight)
            cost = np.where(ok[k], cost, np.inf)
            # Neighbours: the swarm-mates its sensors see whose centres are within reach.
            seen = sensed.radii[k] > 0
            if seen.any():
                seen &= np.linalg.norm(sensed.centers[k] - pos[k], axis=1) <= reach
            if seen.any():
                p_near, v_near = sensed.centers[k][seen], sensed.velocity[k][seen]
                self.constrained[i] += 1
                ok_k = ok[k] & self._clear_of_obstacles(percept, k, cand[k], params.dt)
                ok_k = ok_k if ok_k.any() else ok[k]
                cost = np.where(ok_k, cost, np.inf)
                point, normal = orca_half_spaces(pos[k], vel[k], p_near, v_near,
                                                 float(radius[k]), cfg.tau_s, params.dt)
                blocked = np.einsum("nk,nk->n", desired[k] - point, normal) < 0.0
                if blocked.any():
                    v_des = desired[k]
                    if cfg.side_step > 0:
                        rel = p_near[blocked] - pos[k]
                        p = rel[np.argmin(np.linalg.norm(rel, axis=1))]
                        v_des = v_des + cfg.side_step * np.linalg.norm(v_des) * right_of(p)
                    # ORCA's choice: the permitted velocity nearest the preferred one. Aiming
                    # at v_des itself, a pair stopped at contact distance with v_des pointing
                    # at each other stays stopped: every permitted candidate moves sideways
                    # or away, which costs more than standing still.
                    target = project_into(v_des, point, normal)
                    cost = np.where(ok_k, velocity_cost(cand[k], target, tcfg.cross_weight),
                                    np.inf)
                # Worst violation of each candidate over the neighbours' half-spaces.
                gap = np.einsum("cnk,nk->cn", cand[k][:, None, :] - point[None], normal)
                worst = np.maximum(-gap.min(axis=1), 0.0)
                if not np.any((worst <= 1e-12) & ok_k):
                    self.violated[i] += 1
                    cost = np.where(ok_k, worst, np.inf) + 1e-9 * np.minimum(cost, 1e9)
                else:
                    cost = np.where(worst <= 1e-12, cost, np.inf)
            actions[k] = int(np.argmin(cost))
        return actions

    def _clear_of_obstacles(self, percept: Percept, k: int, cand: FloatArray, dt: float
                            ) -> NDArray[np.bool_]:
        """Which candidate velocities of robot ``k`` of the percept end one step on at least
        ``obstacle_margin_mm`` from every known obstacle and wall (or no nearer than the robot
        is now, when it is nearer already)."""
        known = percept.known.obstacles(int(percept.rows[k]))
        size = percept.size[k]
        pos = percept.position[k]
        now = float(clearance(pos[None], known, size)[0])
        ahead = clearance(pos + cand * dt, known, size)
        # The drive changes each velocity component by dv per step: a robot closing on an
        # obstacle at speed c needs about c^2 / (2 dv / dt) to stop.
        closing = np.maximum(now - ahead, 0.0) / dt
        stop = closing**2 * dt / (2.0 * self.physics.dv)
        return ahead - stop >= min(self.config.obstacle_margin_mm, now)

    def info(self, k: int) -> dict[str, Any]:
        return {"constrained_decisions": int(self.constrained[k]),
                "violated_decisions": int(self.violated[k]), "tau_s": self.config.tau_s}


@dataclass
class OrcaNavigator:
    """``orca`` (module docstring): A*'s plan per robot, tracked under ORCA constraints."""

    config: OrcaConfig = field(default_factory=OrcaConfig)
    astar: AStarConfig = field(default_factory=AStarConfig)
    name: str = "orca"
    closed_loop: bool = False
    knowledge: tuple[str, ...] = GEOMETRIC_KNOWLEDGE  # it plans on the map

    def __post_init__(self) -> None:
        self._planner = AStarPlanner(self.astar)

    def plan(self, scene: Scene, *, seed: int | None = None,
             budget: float | None = None) -> PlanResult:
        """A*'s plan of one robot's problem, under this navigator's name."""
        result = self._planner.plan(scene, seed=seed, budget=budget)
        return replace(result, planner=self.name)

    def steer(self, tracker: Tracker) -> OrcaController:
        """The flight loop's tracker, wrapped in the ORCA constraints."""
        return OrcaController(tracker, self.config)


@registered(NavigatorInfo(
    "orca", "swarm", "orca", OrcaNavigator.knowledge,
    "A* plans tracked under reciprocal velocity obstacles between robots", swarm=True))
def make_orca(*, resolution: float | None = None, **kwargs: Any) -> OrcaNavigator:
    """Registry factory: keywords of :class:`OrcaConfig` and A*'s grid ``resolution`` (mm)."""
    astar = AStarConfig() if resolution is None else AStarConfig(resolution=resolution)
    return OrcaNavigator(OrcaConfig(**kwargs), astar)
