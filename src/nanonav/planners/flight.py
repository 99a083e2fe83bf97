"""The one flight loop: every navigator flies its robots through the one simulator.

:func:`fly` takes any navigator and a batch of scenes. A geometric planner plans each scene
first and the path tracker (:class:`Tracker`) flies the plans; a closed-loop navigator hands
over its own :class:`~nanonav.planners.api.Controller`. Either way the robots are flown by
:class:`~nanonav.world.simulator.Simulator` (the compiled kernels the env runs on), decision
by decision, with each flight's noise drawn from :func:`nanonav.world.seeds.noise_rng` of its
seed, so two navigators given the same seed on the same scene meet the same noise. Every
:class:`~nanonav.planners.api.Execution` is measured the same way from the simulator's
counters and the recorded trajectory (its clearance exactly, segment by segment).

**The tracker** (plan, then track). Each physics step it

1. projects the robot onto the path (progress along it never goes backwards),
2. puts a carrot a short look-ahead further along the path (pure pursuit),
3. sets a desired velocity towards the carrot, at the speed a braking profile allows: the robot
   can only change each velocity component by ``dv`` per step, so it slows before sharp turns
   and tight arcs (a vertex's speed falls with the turn the path makes over the next
   ``curve_window_mm``, see ``_Reference._corner_speeds``) and a little before the goal,
4. evaluates all 27 candidate next velocities at once and takes the action whose velocity is
   closest to the desired one, among those that respect the drive limit, an error across the
   desired direction weighing ``cross_weight`` times one along it (sideways error lengthens the
   flown path, a speed error only slows it).

The tracker knows only the path, not the obstacles (a real tracker follows its reference), so
a path routed through an obstacle ends in ``collision``; a plan that takes too many steps or too
much energy to fly ends in ``timeout`` or ``energy``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanonav.planners.api import (
    KNOWLEDGE,
    Controller,
    Execution,
    Outcome,
    PlanResult,
)
from nanonav.planners.paths import count_waypoints
from nanonav.planners.registry import GEOMETRIC_KNOWLEDGE
from nanonav.world import kernels
from nanonav.world.conditions.robots import robot_scene, swarm_robots
from nanonav.world.geometry import path_length
from nanonav.world.physics import Event, PhysicsParams, candidate_velocities
from nanonav.world.scenes import Scene
from nanonav.world.seeds import noise_rng, swarm_seed
from nanonav.world.sensing import DEFAULT_SENSING, Percept, Perception, Sensing, SensorSuite
from nanonav.world.simulator import SceneEntry, Simulator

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

    lookahead_mm: float = 1.0
    corner_speed_floor: float = 0.2
    goal_speed: float = 0.6
    brake_factor: float = 0.8
    allow_infeasible: bool = False
    window: int = 4
    cross_weight: float = 4.0
    curve_window_mm: float = 2.0
    compensate_flow: bool = False

    def __post_init__(self) -> None:
        for name in ("lookahead_mm", "corner_speed_floor", "goal_speed", "brake_factor",
                     "cross_weight", "curve_window_mm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"TrackerConfig.{name}: must be a finite number > 0, got {value}")
        if self.window < 1:
            raise ValueError(f"TrackerConfig.window: must be >= 1, got {self.window}")


class _Reference:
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
            vc[1:-1] = self._corner_speeds(seg / self.seg_len[:, None], v_max, accel, cfg)
        vc[-1] = min(v_max, cfg.goal_speed * v_max)
        self.vertex_speed = vc
        self.accel = accel
        self.v_max = v_max

    def _corner_speeds(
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


def _velocity_cost(cand: FloatArray, v_des: FloatArray, cross_weight: float) -> FloatArray:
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
        self.refs: list[_Reference | None] = []
        for path, start in zip(paths, starts, strict=True):
            if path is None:
                self.refs.append(None)
                continue
            p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
            if len(p) == 0 or not np.allclose(p[0], start):
                p = np.vstack([start, p])  # the robot is at the start whatever the plan
            self.refs.append(_Reference(p, physics.v_max, accel, cfg))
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
            cost = _velocity_cost(cand[k], desired[k], cfg.cross_weight)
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
                # the path, as replan's travel-time costs assume; riding the current with the
                # drive off instead saved no flights in ABC or pipe flow and lost 2 of 20 in
                # Taylor-Green).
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
        self.refs[i] = _Reference(p, physics.v_max, cfg.brake_factor * physics.dv / physics.dt,
                                  cfg)
        self.seg_index[i] = 0
        self.s_done[i] = 0.0


# ---------------------------------------------------------------------------- flights


@dataclass
class _Flight:
    """Per-robot records of one batch of flights."""

    n: int
    limit: int
    think: FloatArray = field(init=False)
    traj: FloatArray = field(init=False)
    event: NDArray[np.int8] = field(init=False)

    def __post_init__(self) -> None:
        self.think = np.zeros(self.n)
        self.traj = np.empty((self.n, self.limit + 1, 3))
        self.event = np.zeros(self.n, dtype=np.int8)


def refuses(navigator: Any, sensing: Sensing) -> str | None:
    """Why ``navigator`` cannot fly with ``sensing`` (None: it can): a knowledge level it does
    not declare, or a navigator's own reason (``refuses_sensing``, e.g. a learned policy
    trained with sensors of another reach)."""
    knowledge = sensing.level
    if knowledge not in KNOWLEDGE:
        raise ValueError(f"knowledge: unknown level {knowledge!r} (choose from "
                         f"{', '.join(KNOWLEDGE)})")
    levels = tuple(getattr(navigator, "knowledge", GEOMETRIC_KNOWLEDGE))
    if knowledge not in levels:
        return (f"{navigator.name} needs {' or '.join(repr(k) for k in levels)} knowledge, "
                f"was given {knowledge!r}")
    own = getattr(navigator, "refuses_sensing", None)
    return own(sensing) if own is not None else None


def fly(
    navigator: Any,
    scenes: Sequence[Scene],
    seeds: Sequence[int | None],
    *,
    physics: PhysicsParams | None = None,
    sensing: Sensing = DEFAULT_SENSING,
    budget: float | None = None,
) -> list[Outcome]:
    """Fly ``navigator`` once on each scene (all at once, in one simulator) and return one
    :class:`Outcome` per scene.

    ``seeds[k]`` seeds scene ``k``'s planning (a geometric planner's random choices) and,
    through :func:`~nanonav.world.seeds.noise_rng`, its physics noise. Each navigator knows its
    scene only at ``sensing.level`` (a geometric planner plans on that view; a closed-loop
    controller is handed percepts, :mod:`nanonav.world.sensing`), and its sensors reach
    ``sensing.range_mm``. A navigator that cannot use the level refuses: every outcome is
    ``no_path`` with the reason in ``plan.info["refused"]``.
    """
    params = physics if physics is not None else PhysicsParams()
    scenes, seeds = list(scenes), list(seeds)
    if len(seeds) != len(scenes):
        raise ValueError(f"seeds: expected {len(scenes)} seeds, got {len(seeds)}")
    return _fly(navigator, scenes, seeds, params, sensing, budget)


def fly_swarm(
    navigator: Any,
    scene: Scene,
    seed: int | None,
    *,
    physics: PhysicsParams | None = None,
    sensing: Sensing = DEFAULT_SENSING,
    budget: float | None = None,
) -> list[Outcome]:
    """Fly the swarm of ``scene`` (its ``robots``; a scene without them is a swarm of one) and
    return one :class:`Outcome` per robot, in the order of ``robots``.

    Each robot plans (or decides) on its own problem
    (:func:`~nanonav.world.conditions.robots.robot_scene`: its start and goal, the other robots
    unseen), which is what ``independent`` means; the robots then fly in one simulator in lockstep,
    where they can touch (:meth:`~nanonav.world.simulator.Simulator.start_swarm`). Robot ``k``'s
    seed is :func:`~nanonav.world.seeds.swarm_seed` of ``seed``. The trajectories are time-aligned:
    point t of every robot's is where it was after physics step t, from t = 0 to the step that ended
    its episode. ``plan.info`` carries ``robot`` (k) and ``robot_contact`` (the robot it touched,
    or None)."""
    params = physics if physics is not None else PhysicsParams()
    robots = swarm_robots(scene)
    scenes = [robot_scene(scene, k) for k in range(len(robots))]
    seeds = [swarm_seed(seed, k) for k in range(len(robots))]
    return _fly(navigator, scenes, seeds, params, sensing, budget, swarm=scene)


def _fly(navigator: Any, scenes: list[Scene], seeds: list[int | None], params: PhysicsParams,
         sensing: Sensing, budget: float | None, swarm: Scene | None = None) -> list[Outcome]:
    """:func:`fly` (``swarm`` None: each scene on its own) or :func:`fly_swarm` (``scenes``
    are the robots' own problems in ``swarm``)."""
    why = refuses(navigator, sensing)
    if why is not None:
        out = [_refused(navigator.name, sc, why) for sc in scenes]
        if swarm is not None:
            out = [Outcome(replace(o.plan, info={**o.plan.info, "robot": k,
                                                 "robot_contact": None}), o.execution)
                   for k, o in enumerate(out)]
        return out
    perception = Perception(scenes, sensing)
    known = perception.known.scenes
    plans: list[PlanResult | None] = [None] * len(scenes)
    if getattr(navigator, "closed_loop", False):
        controller: Controller = navigator.controller(known, physics=params, sensing=sensing)
    else:  # a geometric planner plans on what its level knows
        plans = [navigator.plan(sc, seed=s, budget=budget)
                 for sc, s in zip(known, seeds, strict=True)]
        starts = np.stack([sc.start_array for sc in scenes]) if scenes else np.zeros((0, 3))
        controller = Tracker([p.path if p.success else None for p in plans], starts, params,
                             getattr(navigator, "tracker", None))  # a planner's own settings
        steer = getattr(navigator, "steer", None)  # a navigator's own use of the tracker
        if steer is not None:
            controller = steer(controller)
    flying = np.array([p is None or p.success for p in plans], dtype=bool)
    entries = [SceneEntry.of(sc) for sc in scenes]
    sim = Simulator(len(scenes), params, interval=controller.decision_interval,
                    sensing_range_mm=sensing.range_mm, max_counts=_max_counts(entries))
    sim.seed([noise_rng(s) for s in seeds])
    if swarm is not None:
        sim.start_swarm(np.arange(len(scenes)), SceneEntry.of(swarm))
    elif scenes:
        sim.start(np.arange(len(scenes)), entries)
    sim.leave(np.flatnonzero(~flying))
    rec = _run(sim, controller, perception, flying)
    out = []
    for k, sc in enumerate(scenes):
        plan = plans[k]
        if plan is not None and not plan.success:
            out.append(Outcome(plan, failed_execution(sc, plan.reason)))
            continue
        ex = _execution(sim, rec, k, sc)
        if plan is None:  # a closed-loop navigator: the flight is the plan
            plan = PlanResult(
                planner=navigator.name, success=ex.success, reason=ex.reason,
                path=ex.trajectory, planning_time_s=float(rec.think[k]),
                nodes=int(sim.decisions[k]), waypoints=count_waypoints(ex.trajectory),
                info={**controller.info(k), "decision_interval": controller.decision_interval,
                      "batch_size": len(scenes)})
        elif controller.timed:  # a geometric plan steered by a deciding controller (orca)
            think = float(rec.think[k])
            plan = replace(plan, planning_time_s=plan.planning_time_s + think,
                           info={**plan.info, **controller.info(k), "decision_time_s": think})
        if swarm is not None:
            hit = int(sim.robot_hit[k])
            plan = replace(plan, info={**plan.info, "robot": k,
                                       "robot_contact": hit if hit >= 0 else None})
        out.append(Outcome(plan, ex))
    return out


def solve(
    planner: Any,
    scene: Scene,
    *,
    seed: int | None = None,
    physics: PhysicsParams | None = None,
    budget: float | None = None,
    sensing: Sensing = DEFAULT_SENSING,
) -> Outcome:
    """Fly ``planner`` on one scene (:func:`fly` with a batch of one). The same seed gives the
    same plan and the same flown trajectory."""
    return fly(planner, [scene], [seed], physics=physics, sensing=sensing, budget=budget)[0]


def _max_counts(entries: Sequence[SceneEntry]) -> tuple[int, int]:
    if not entries:
        return (0, 0)
    return (max(e.obstacles.n_spheres for e in entries),
            max(e.obstacles.n_boxes for e in entries))


def _run(sim: Simulator, controller: Controller, perception: Perception,
         flying: NDArray[np.bool_]) -> _Flight:
    """Perceive, decide and fly until every flying robot's episode has ended."""
    rec = _Flight(sim.n, int(sim.limit.max()) if sim.n else 0)
    rec.traj[:, 0] = sim.pos
    running = flying.copy()
    interval = controller.decision_interval
    senses = controller.senses
    while running.any():
        rows = np.flatnonzero(running)
        tic = time.perf_counter()
        actions = controller.act(perception.perceive(sim, rows, senses))
        if controller.timed:  # a batch's decision time is shared by its robots
            rec.think[rows] += (time.perf_counter() - tic) / len(rows)
        before = sim.steps[rows].copy()
        adv = sim.advance(actions, rows, interval=interval, record=True)
        for j in range(interval):
            moved = adv.taken > j
            rec.traj[rows[moved], before[moved] + j + 1] = adv.trace[moved, j]
        ended = adv.event != 0
        rec.event[rows[ended]] = adv.event[ended]
        running[rows[ended]] = False
    return rec


def _execution(sim: Simulator, rec: _Flight, k: int, scene: Scene) -> Execution:
    """Flight ``k``'s :class:`Execution` from the simulator's counters and its trajectory."""
    steps = int(sim.steps[k])
    traj = rec.traj[k, : steps + 1].copy()
    reason = Event(int(rec.event[k])).reason
    return Execution(
        success=reason == "goal",
        reason=reason,
        trajectory=traj,
        path_length_mm=path_length(traj),
        steps=steps,
        energy_left=float(sim.energy[k]),
        feasible_fraction=1.0 - int(sim.infeasible[k]) / steps if steps else 1.0,
        near_fraction=int(sim.near[k]) / steps if steps else 0.0,
        min_clearance_mm=kernels.path_clearance(traj, scene.obstacles(), scene.size_array),
    )


def failed_execution(scene: Scene, reason: str) -> Execution:
    """The execution of a plan that was never flown (the navigator failed or refused): the
    robot stays at the start, and the reason is the navigator's."""
    start = scene.start_array
    return Execution(
        success=False,
        reason=reason,
        trajectory=start[None].copy(),
        path_length_mm=0.0,
        steps=0,
        energy_left=1.0,
        feasible_fraction=1.0,
        near_fraction=0.0,
        min_clearance_mm=kernels.path_clearance(start[None], scene.obstacles(),
                                                scene.size_array),
    )


def _refused(name: str, scene: Scene, why: str) -> Outcome:
    plan = PlanResult(planner=name, success=False, reason="no_path",
                      path=scene.start_array[None].copy(), planning_time_s=0.0, nodes=0,
                      waypoints=1, info={"refused": why})
    return Outcome(plan, failed_execution(scene, "no_path"))


def warm_up() -> None:
    """Load (or compile) the simulator's and the clearance kernels once, outside any timing."""
    from nanonav.world.generators import ScenarioSpec, generate

    scene = generate(ScenarioSpec(size=50.0, kind="sphere", difficulty="simple", seed=0))
    path = np.stack([scene.start_array, scene.goal_array])
    sim = Simulator(1, PhysicsParams(), interval=4, max_counts=(1, 1))
    sim.seed([noise_rng(0)])
    sim.start(np.arange(1), [SceneEntry.of(scene)])
    sim.advance(np.array([13]), record=True)
    kernels.path_clearance(path, scene.obstacles(), scene.size_array)
