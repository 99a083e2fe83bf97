"""The swarm suite's rows (issue 14): one row per navigator x swarm scene x run seed.

A swarm cell (a :class:`~nanonav.bench.grid.Cell` whose conditions have ``robots`` > 1) is
flown by :func:`~nanonav.planners.flight.fly_swarm`: all robots of a scene in one simulator.
Its row starts like every row (:func:`~nanonav.bench.rows.row_head`) and holds the swarm's
figures (:func:`~nanonav.planners.swarm.summary.swarm_summary`: ``robots``, ``reached``,
``all_reached``, ``robot_collisions``, ``makespan_s``, ``flown_mm``) plus

- ``astar_mm``: the sum of the robots' single-robot A* plan lengths (each robot alone on the
  map, the reference a swarm's detours are measured against), and ``length_ratio`` =
  ``flown_mm / astar_mm`` (NaN when A* found no path for some robot);
- ``decisions``: the robots' decisions (each robot one per ``decision_interval`` physics steps
  of its own flight), and ``timing.ms_per_decision_robot``: the navigator's planning and
  decision time over them, ms (tracking a geometric plan is execution and not counted, the
  simulator's lockstep flight neither);
- ``robot_reasons``: how the robots' episodes ended (``robot`` for a robot-robot contact).

The generic fields keep their meaning for the swarm as a whole: ``success`` is
``all_reached``; ``reason`` is ``goal`` when all reached, else ``robot`` when some robot
touched another, else the commonest way a robot failed; lengths are sums over the robots,
``steps`` and ``time_s`` the makespan. Rows keep no trajectories (a large swarm's flights
would swell the rows file); ``benchmarks/swarm_figures.py`` flies a suite scene again to draw
them.
"""

from __future__ import annotations

import functools
import math
import time
from collections import Counter
from collections.abc import Sequence
from typing import Any

from nanonav.bench.grid import Cell, PlannerEntry
from nanonav.bench.rows import failed_fields, row_head
from nanonav.bench.work import Task, planner_for, scene_for, scene_or_error
from nanonav.world.conditions.robots import robot_scene, swarm_robots
from nanonav.world.scenes import Scene
from nanonav.world.seeds import run_seed

#: The unscored swarm every navigator flies once per process before it is timed (a training
#: seed, never an evaluation scene): swarm-only start-up (robot contact kernels) is not timed.
WARM_UP_SWARM = Cell("sphere", "simple", 50.0, conditions=(("robots", 4),
                                                           ("robot_layout", "swap")))
_WARM: set[tuple[Any, ...]] = set()


def is_swarm_cell(cell: Cell) -> bool:
    """Whether ``cell``'s scenes are swarms (its conditions ask for more than one robot)."""
    return int(dict(cell.conditions).get("robots", 1)) > 1


def run_swarm_task(task: Task) -> list[dict[str, Any]]:
    """The rows of a task on a swarm cell: every wanted navigator x scene x run seed."""
    scenes = {s: scene_or_error(task.cell, s) for s in task.scene_seeds}
    rows: list[dict[str, Any]] = []
    for entry in task.planners:
        planner = planner_for(entry, task.physics, warm=True)
        _warm_swarm(planner, entry, task)
        for seed in task.seeds:
            for s in task.scene_seeds:
                if not task.wanted(entry.key, s, seed):
                    continue
                scene = scenes[s]
                if not isinstance(scene, Scene):  # a scene that could not be generated
                    rows.append({**row_head(task, entry, planner, s, seed, None),
                                 **failed_fields(f"{type(scene).__name__}: {scene}")})
                    continue
                rows.append(_swarm_row(task, entry, planner, s, seed, scene))
    return rows


def _fly(planner: Any, entry: PlannerEntry, task: Task, scene: Scene, seed: int) -> list[Any]:
    from nanonav.planners import fly_swarm

    return fly_swarm(planner, scene, seed, physics=task.physics, sensing=task.sensing,
                     budget=entry.budget)


def _warm_swarm(planner: Any, entry: PlannerEntry, task: Task) -> None:
    key = (entry.name, entry.kwargs, task.physics, task.sensing)
    if key in _WARM:
        return
    _WARM.add(key)
    try:
        _fly(planner, entry, task, scene_for(WARM_UP_SWARM, 0), 0)
    except Exception:  # a navigator that fails here fails on the scored scenes too: as rows
        pass


def _swarm_row(task: Task, entry: PlannerEntry, planner: Any, scene_seed: int, seed: int,
               scene: Scene) -> dict[str, Any]:
    from nanonav.planners.swarm.summary import swarm_summary

    row = row_head(task, entry, planner, scene_seed, seed, scene)
    cond = dict(task.cell.conditions)
    row.update(robot_layout=str(cond.get("robot_layout", "random")),
               flow=str(cond.get("flow", "none")), flow_speed=float(cond.get("flow_speed", 0.0)))
    try:
        tic = time.perf_counter()
        outcomes = _fly(planner, entry, task, scene, run_seed(scene_seed, seed))
        wall = time.perf_counter() - tic
    except Exception as exc:  # one failing swarm is a row, not a lost run
        row.update(failed_fields(f"{type(exc).__name__}: {exc}"))
        return row
    summary = swarm_summary(outcomes, task.physics)
    reasons = robot_reasons(outcomes)
    astar = astar_length_sum(task.cell, scene_seed)
    decisions = sum(math.ceil(o.execution.steps / int(o.plan.info.get("decision_interval", 1)))
                    for o in outcomes)
    think = sum(float(o.plan.planning_time_s) for o in outcomes)
    steps = sum(o.execution.steps for o in outcomes)
    row.update(
        **summary,
        astar_mm=astar,
        length_ratio=summary["flown_mm"] / astar if astar > 0 else math.nan,
        decisions=decisions,
        robot_reasons=dict(sorted(reasons.items())),
        success=bool(summary["all_reached"]),
        reason=swarm_reason(reasons),
        plan_success=all(o.plan.success for o in outcomes),
        plan_reason="goal" if all(o.plan.success for o in outcomes) else "no_path",
        plan_length_mm=math.nan,  # plans of closed-loop navigators are their flights
        plan_clearance_mm=math.nan,
        path_length_mm=summary["flown_mm"],
        steps=max(int(o.execution.steps) for o in outcomes),
        time_s=summary["makespan_s"],
        energy_left=_mean([o.execution.energy_left for o in outcomes]),
        energy_used=1.0 - _mean([o.execution.energy_left for o in outcomes]),
        feasible_fraction=_weighted([o.execution.feasible_fraction for o in outcomes],
                                    outcomes),
        near_fraction=_weighted([o.execution.near_fraction for o in outcomes], outcomes),
        min_clearance_mm=min(float(o.execution.min_clearance_mm) for o in outcomes),
        nodes=sum(int(o.plan.nodes) for o in outcomes),
        waypoints=sum(int(o.plan.waypoints) for o in outcomes),
        info={"robot_steps": steps},
        timing={"planning_time_s": think, "wall_s": wall,
                "ms_per_decision_robot": 1e3 * think / decisions if decisions else math.nan},
    )
    return row


def robot_reasons(outcomes: Sequence[Any]) -> Counter[str]:
    """How the robots' episodes ended: their execution reasons, ``robot`` for a robot whose
    flight ended touching another robot."""
    return Counter("robot" if o.plan.info.get("robot_contact") is not None
                   else str(o.execution.reason) for o in outcomes)


def swarm_reason(reasons: Counter[str]) -> str:
    """The swarm's ``reason``: ``goal`` when every robot reached, ``robot`` when any touched
    another, else the commonest way a robot failed (ties: alphabetical)."""
    failed = {k: v for k, v in reasons.items() if k != "goal"}
    if not failed:
        return "goal"
    if "robot" in failed:
        return "robot"
    return min(failed, key=lambda k: (-failed[k], k))


@functools.lru_cache(maxsize=64)
def astar_length_sum(cell: Cell, scene_seed: int) -> float:
    """The sum of the single-robot A* plan lengths of scene ``scene_seed``'s robots (each
    alone on the scene's obstacles), mm; NaN when A* finds no path for some robot."""
    from nanonav.world.geometry import path_length

    scene = scene_for(cell, scene_seed)
    astar = _astar()
    total = 0.0
    for k in range(len(swarm_robots(scene))):
        plan = astar.plan(robot_scene(scene, k), seed=0)
        if not plan.success:
            return math.nan
        total += path_length(plan.path)
    return total


@functools.lru_cache(maxsize=1)
def _astar() -> Any:
    from nanonav.planners import make_planner

    return make_planner("astar")


def _mean(values: Sequence[float]) -> float:
    return float(sum(values) / len(values)) if values else math.nan


def _weighted(values: Sequence[float], outcomes: Sequence[Any]) -> float:
    steps = [o.execution.steps for o in outcomes]
    total = sum(steps)
    return float(sum(v * s for v, s in zip(values, steps, strict=True)) / total) if total \
        else 1.0


# ------------------------------------------------------------------ aggregation


def aggregate_swarm(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The figures of one navigator on one swarm cell, from its rows.

    ``all_reached`` (share of scenes, with its Wilson 95% interval ``lo``/``hi``),
    ``robot_success`` (reached robots over all robots), ``collisions_mean`` (robots touched
    per scene) and ``collision_scenes`` (scenes with any contact), ``makespan_median_s`` and
    ``length_ratio`` (mean) over the scenes where every robot reached (a crashed robot's short
    flight would shorten both), ``length_ratio_all`` over every scene, ``ms_per_decision``
    (all the navigator's planning and decision time over all its robots' decisions, ms) and
    ``errors`` (rows whose flight raised).
    """
    from nanonav.bench.metrics import mean, percentile, wilson_interval

    ok = [r for r in rows if r.get("reason") != "error"]
    done = [r for r in ok if r.get("all_reached")]
    lo, hi = wilson_interval(len(done), len(rows))
    robots = sum(int(r["robots"]) for r in ok)
    decisions = sum(int(r["decisions"]) for r in ok)
    think = sum(float(r["timing"]["planning_time_s"]) for r in ok)
    return {
        "n": len(rows),
        "robots": robots // len(ok) if ok else 0,
        "all_reached": len(done) / len(rows) if rows else math.nan,
        "lo": lo,
        "hi": hi,
        "robot_success": sum(int(r["reached"]) for r in ok) / robots if robots else math.nan,
        "collisions_mean": mean(float(r["robot_collisions"]) for r in ok),
        "collisions_total": sum(int(r["robot_collisions"]) for r in ok),
        "collision_scenes": sum(int(r["robot_collisions"]) > 0 for r in ok),
        "makespan_median_s": percentile([float(r["makespan_s"]) for r in done], 50),
        "length_ratio": mean(r.get("length_ratio") for r in done),
        "length_ratio_all": mean(r.get("length_ratio") for r in ok),
        "ms_per_decision": 1e3 * think / decisions if decisions else math.nan,
        "errors": len(rows) - len(ok),
    }
