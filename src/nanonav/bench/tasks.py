"""The unit of benchmark work: every listed planner on a chunk of one cell's scenes.

:func:`run_task` is what an executor runs in a worker (a pool process or a Ray task): it builds
each planner once per process (warmed up on an unscored scene so one-off start-up is not timed),
generates the scenes from their seeds, plans and executes every (planner, scene, run seed) and
returns one row per triple. Rows are deterministic: the scene comes from its seed, every planner
gets the same run seed on it (:func:`run_seed`, paired), and only the fields in
:data:`~nanonav.bench.rows.TIMING_FIELDS` depend on the wall clock.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from nanonav.bench.suites import Cell, PlannerEntry
from nanonav.world import generators
from nanonav.world.geometry import path_clearance, path_length
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene, to_dict
from nanonav.world.seeds import run_seed
from nanonav.world.sensing import DEFAULT_SENSING, Sensing

#: Trajectory coordinates in the rows are rounded to this many decimals (0.1 um).
COORD_DECIMALS = 4


@dataclass(frozen=True)
class Task:
    """One unit of work: every listed planner on a chunk of one cell's scenes."""

    suite: str
    cell: Cell
    planners: tuple[PlannerEntry, ...]
    scene_seeds: tuple[int, ...]
    seeds: tuple[int, ...]
    physics: PhysicsParams
    figure_seeds: tuple[int, ...]
    config_id: str
    code: Mapping[str, Any]
    #: ``(planner key, scene_seed, seed)`` still to run; None runs all of them.
    todo: frozenset[tuple[str, int, int]] | None = None
    #: What the navigators may know (docs/design.md, *Knowledge*) and their sensors' reach.
    sensing: Sensing = DEFAULT_SENSING

    def wanted(self, planner: str, scene_seed: int, seed: int) -> bool:
        return self.todo is None or (planner, scene_seed, seed) in self.todo

    @property
    def size(self) -> int:
        if self.todo is not None:
            return len(self.todo)
        return len(self.planners) * len(self.scene_seeds) * len(self.seeds)


# ------------------------------------------------------------------ registry and seeds


def load_registry() -> None:
    """Import the planner package so every navigator is registered (learned ones lazily:
    their module is imported when a suite builds them; when it, or torch, is absent they
    cannot be built, and suites report them missing)."""
    importlib.import_module("nanonav.planners")


@functools.lru_cache(maxsize=256)
def scene_for(cell: Cell, scene_seed: int) -> Scene:
    """The (deterministic) scene ``scene_seed`` of ``cell``, cached per process: the family's
    scene, with the cell's conditions drawn from the scene seed's own child stream."""
    cond = cell.conditions_spec()
    if cond is None:
        return generators.generate(cell.spec(scene_seed))
    from nanonav.world.conditions import generate_with

    return generate_with(cell.spec(scene_seed), cond)


def scene_id(scene: Scene) -> str:
    """Short content hash of a scene: rows on the same scene share it (pairing is checkable)."""
    return hashlib.sha256(scene.to_json().encode()).hexdigest()[:12]


_PLANNERS: dict[tuple[Any, ...], Any] = {}
_WARM: set[tuple[Any, ...]] = set()
#: The unscored scene every planner plans once per process before it is timed (a training
#: seed, never an evaluation scene).
WARM_UP = Cell("sphere", "simple", 50.0)


def _planner(entry: PlannerEntry, physics: PhysicsParams, *, warm: bool = False) -> Any:
    """The navigator of ``entry``, built once per process. ``warm`` flies one unscored scene
    first, so one-off costs (numba compilation, torch start-up) are not timed."""
    from nanonav.planners import make_planner, solve

    key = (entry.name, entry.kwargs)
    if key not in _PLANNERS:
        _PLANNERS[key] = make_planner(entry.name, **dict(entry.kwargs))
    if warm and (key, physics) not in _WARM:
        _WARM.add((key, physics))
        try:
            solve(_PLANNERS[key], scene_for(WARM_UP, 0), seed=0, physics=physics,
                  budget=entry.budget)
        except Exception:  # a planner that fails here fails on the scored scenes too: as rows
            pass
    return _PLANNERS[key]


def check_planners(
    entries: Iterable[PlannerEntry], physics: PhysicsParams | None = None
) -> dict[str, str]:
    """Planners that cannot be built here (by entry key), with the reason (unregistered,
    model file missing, ...)."""
    load_registry()
    from nanonav.planners import available_planners

    missing = {}
    names = set(available_planners())
    for e in entries:
        if e.name not in names:
            missing[e.key] = "not registered"
            continue
        try:
            _planner(e, physics or PhysicsParams())
        except Exception as exc:  # a planner that cannot be built is reported, not fatal
            missing[e.key] = f"cannot be built: {type(exc).__name__}: {exc}"
    return missing


def check_cells(cells: Iterable[Cell], seed: int) -> dict[str, str]:
    """Cells whose scene family is not registered (or whose spec is invalid), with why."""
    missing = {}
    for c in cells:
        try:
            c.spec(seed)
            c.conditions_spec()
            if c.knowledge not in (None, "full", "map", "local"):
                raise ValueError(f"knowledge: unknown level {c.knowledge!r}")
        except (ValueError, TypeError) as exc:
            missing[c.key] = str(exc)
    return missing


# ------------------------------------------------------------------ the task function


def run_task(task: Task) -> list[dict[str, Any]]:
    """Run one task and return its rows (executed in a worker). A swarm cell's rows are one
    per swarm scene (:mod:`nanonav.bench.swarm`)."""
    load_registry()
    from nanonav.bench.swarm import is_swarm_cell, run_swarm_task  # it imports this module

    if is_swarm_cell(task.cell):
        return run_swarm_task(task)
    scenes = {s: _scene_or_error(task.cell, s) for s in task.scene_seeds}
    rows: list[dict[str, Any]] = []
    for entry in task.planners:
        planner = _planner(entry, task.physics, warm=True)
        for seed in task.seeds:
            wanted = [s for s in task.scene_seeds if task.wanted(entry.key, s, seed)]
            pairs = [(s, scenes[s]) for s in wanted if isinstance(scenes[s], Scene)]
            outcomes = _solve_all(planner, entry, pairs, seed, task) if pairs else []
            for (s, scene), outcome in zip(pairs, outcomes, strict=True):
                rows.append(_row(task, entry, planner, s, seed, scene, outcome))
            for s in wanted:  # a scene that could not be generated is an error row per planner
                if not isinstance(scenes[s], Scene):
                    rows.append(_row(task, entry, planner, s, seed, None, scenes[s]))
    return rows


def _scene_or_error(cell: Cell, scene_seed: int) -> Scene | Exception:
    try:
        return scene_for(cell, scene_seed)
    except Exception as exc:  # e.g. GenerationError: reported in the rows, not fatal
        return exc


def _solve_all(
    planner: Any, entry: PlannerEntry, pairs: list[tuple[int, Scene]], seed: int, task: Task
) -> list[Any]:
    """Outcomes (or the exception raised) for each scene: the whole chunk in one flight, or,
    when that fails, one scene at a time to pin the failure on a scene."""
    from nanonav.planners import fly

    seeds = [run_seed(s, seed) for s, _ in pairs]
    scenes = [sc for _, sc in pairs]
    try:
        return fly(planner, scenes, seeds, physics=task.physics, budget=entry.budget,
                   sensing=task.sensing)
    except Exception:
        pass
    out: list[Any] = []
    for sc, rs in zip(scenes, seeds, strict=True):
        try:
            out.append(fly(planner, [sc], [rs], physics=task.physics, budget=entry.budget,
                           sensing=task.sensing)[0])
        except Exception as exc:  # one failing scene is a row, not a lost run
            out.append(exc)
    return out


def _info_fields(info: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Scalar planner info, split into deterministic fields and timing fields."""
    plain, timing = {}, {}
    for k, v in info.items():
        if not isinstance(v, bool | int | float | str | type(None)):
            continue
        (timing if "time" in k else plain)[k] = v
    return plain, timing


def _row(
    task: Task, entry: PlannerEntry, planner: Any, scene_seed: int, seed: int,
    scene: Scene | None, outcome: Any,
) -> dict[str, Any]:
    row = row_head(task, entry, planner, scene_seed, seed, scene)
    if isinstance(outcome, Exception) or scene is None:
        row.update(failed_fields(f"{type(outcome).__name__}: {outcome}"))
        return row
    plan, ex = outcome.plan, outcome.execution
    info, timing = _info_fields(plan.info)
    row.update(
        success=bool(ex.success),
        reason=str(ex.reason),
        plan_success=bool(plan.success),
        plan_reason=str(plan.reason),
        plan_length_mm=path_length(plan.path),
        plan_clearance_mm=_plan_clearance(plan.path, scene),
        path_length_mm=float(ex.path_length_mm),
        steps=int(ex.steps),
        time_s=float(ex.steps) * task.physics.dt,
        energy_left=float(ex.energy_left),
        energy_used=1.0 - float(ex.energy_left),
        feasible_fraction=float(ex.feasible_fraction),
        near_fraction=float(ex.near_fraction),
        min_clearance_mm=float(ex.min_clearance_mm),
        nodes=int(plan.nodes),
        waypoints=int(plan.waypoints),
        info=info,
        timing={"planning_time_s": float(plan.planning_time_s), **timing},
    )
    if scene_seed in task.figure_seeds:
        row["trajectory"] = np.round(np.asarray(ex.trajectory), COORD_DECIMALS).tolist()
        row["plan"] = np.round(np.asarray(plan.path), COORD_DECIMALS).tolist()
        row["scene"] = to_dict(scene)
    return row


def row_head(
    task: Task, entry: PlannerEntry, planner: Any, scene_seed: int, seed: int,
    scene: Scene | None,
) -> dict[str, Any]:
    """The fields every row starts with: what ran on which scene, under which configuration."""
    cell = task.cell
    return {
        "suite": task.suite,
        "cell": cell.key,
        "kind": cell.kind,
        "difficulty": cell.difficulty,
        "size": float(cell.size),
        "planner": entry.key,
        "planner_config": entry.config_id(),
        **dict(entry.tags),
        "closed_loop": bool(getattr(planner, "closed_loop", False)),
        "scene_seed": int(scene_seed),
        "seed": int(seed),
        "run_seed": run_seed(scene_seed, seed),
        "scene_id": scene_id(scene) if scene is not None else None,
        "straight_distance_mm": scene.straight_distance if scene is not None else math.nan,
        "config_id": task.config_id,
        "code": dict(task.code),
        "knowledge": task.sensing.level,
    }


def failed_fields(error: str) -> dict[str, Any]:
    """The outcome fields of a row whose scene or flight raised ``error``."""
    return {
        "success": False, "reason": "error", "plan_success": False, "plan_reason": "error",
        "plan_length_mm": math.nan, "plan_clearance_mm": math.nan, "path_length_mm": math.nan,
        "steps": 0, "time_s": 0.0,
        "energy_left": 1.0, "energy_used": 0.0, "feasible_fraction": math.nan,
        "near_fraction": math.nan, "min_clearance_mm": math.nan, "nodes": 0, "waypoints": 0,
        "info": {}, "timing": {"planning_time_s": math.nan}, "error": error,
    }


def _plan_clearance(path: Any, scene: Scene) -> float:
    """Exact smallest clearance of a geometric plan (< 0: it cuts through an obstacle)."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(p) < 2:
        return math.nan
    return float(path_clearance(p, scene.obstacles(), scene.size_array))
