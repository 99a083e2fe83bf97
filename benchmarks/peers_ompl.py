"""nanonav's planners beside OMPL's RRT*, RRTConnect and BIT* on the same scenes.

Every planner gets the same scene, the same clearance (``d_safe`` from obstacles and walls) and
the same time budget. OMPL sees the scene through a Python state validity checker (a state is
valid when its clearance is at least ``d_safe``, computed by nanonav's exact kernel) and checks
motions at its default discrete resolution, as a typical OMPL user would. Every path, peer or
ours, is then re-checked with nanonav's exact continuous test (``path_clearance``), and paths
that come closer than ``d_safe`` are reported as violations.

Printed per planner: success, time to the first solution (median), final path length / straight
line (median; raw and after simplification: OMPL's default ``simplifySolution``, nanonav's
shortcut and corner cutting), violations. Needs the
``peers`` extra (``pip install ompl``); without it the script says so and exits 2.

    .venv/bin/python benchmarks/peers_ompl.py --scenes 30 --budget 1.0
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from nanonav.planners import make_planner, warm_up
from nanonav.planners.paths import ClearanceChecker
from nanonav.world import ScenarioSpec, Scene, generate
from nanonav.world.generators import EVAL_SEED_OFFSET
from nanonav.world.geometry import path_clearance, path_length
from nanonav.world.kernels import segment_clearance_kernel

OMPL_PLANNERS = ("RRTstar", "RRTConnect", "BITstar")


def import_ompl():
    """OMPL's modules, or None with the reason printed."""
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:
        print(f"peers_ompl: OMPL's Python bindings cannot be imported ({exc}). Install the "
              "'peers' extra: .venv/bin/pip install ompl", file=sys.stderr)
        return None
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    return ob, og, ou


def _validity(scene: Scene, d_safe: float):
    """A state validity callback: clearance >= d_safe, by nanonav's exact kernel."""
    arrays = ClearanceChecker(scene, d_safe).arrays
    buf = np.zeros((1, 3))

    def valid(state) -> bool:
        buf[0, 0], buf[0, 1], buf[0, 2] = state[0], state[1], state[2]
        return bool(segment_clearance_kernel(buf, buf, *arrays, -math.inf)[0] >= d_safe)

    return valid


def _setup(ompl, scene: Scene, d_safe: float, planner: str, first_only: bool):
    ob, og, _ = ompl
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for k in range(3):
        bounds.setLow(k, 0.0)
        bounds.setHigh(k, float(scene.size[k]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(_validity(scene, d_safe))
    start, goal = space.allocState(), space.allocState()
    for k in range(3):
        start[k], goal[k] = scene.start[k], scene.goal[k]
    ss.setStartAndGoalStates(start, goal)
    si = ss.getSpaceInformation()
    objective = ob.PathLengthOptimizationObjective(si)
    if first_only:
        objective.setCostThreshold(ob.Cost(math.inf))  # any solution satisfies: stop at it
    ss.setOptimizationObjective(objective)
    ss.setPlanner(getattr(og, planner)(si))
    return ss, (space, bounds, start, goal, objective)  # keep the bindings' objects alive


def _states(path) -> np.ndarray:
    return np.array([[path.getState(i)[k] for k in range(3)] for i in range(path.getStateCount())])


def run_ompl(ompl, scene: Scene, planner: str, budget: float, d_safe: float, seed: int) -> dict:
    """First-solution time (a run that stops at the first solution) and the final raw and
    simplified paths of a full-budget run."""
    ompl[2].RNG.setSeed(seed + 1)
    ss, _keep = _setup(ompl, scene, d_safe, planner, first_only=True)
    t0 = time.perf_counter()
    ss.solve(budget)
    first = time.perf_counter() - t0 if ss.haveExactSolutionPath() else None
    ompl[2].RNG.setSeed(seed + 1)
    ss, _keep = _setup(ompl, scene, d_safe, planner, first_only=False)
    ss.solve(budget)
    row = {"planner": f"ompl {planner}", "success": bool(ss.haveExactSolutionPath()),
           "first_solution_s": first}
    if row["success"]:
        raw = _states(ss.getSolutionPath())
        ss.simplifySolution()
        simple = _states(ss.getSolutionPath())
        obs, size = scene.obstacles(), scene.size
        row.update(length=path_length(raw), simplified=path_length(simple),
                   clearance=path_clearance(raw, obs, size),
                   simplified_clearance=path_clearance(simple, obs, size))
    return row


def run_ours(scene: Scene, name: str, budget: float, seed: int) -> dict:
    plan = make_planner(name).plan(scene, seed=seed, budget=budget)
    row = {"planner": name, "success": plan.success,
           "first_solution_s": plan.info.get("first_solution_time_s", plan.planning_time_s)
           if plan.success else None}
    if plan.success:
        # "raw": the search's own path (A*'s grid path, RRT*'s tree path; every edge of both
        # is d_safe-clear by construction), "simplified": after nanonav's smoothing, the path
        # the planner returns, re-checked here with the exact test.
        c = path_clearance(plan.path, scene.obstacles(), scene.size)
        raw = plan.info.get("tree_cost_mm", plan.info.get("raw_length_mm", plan.length_mm))
        row.update(length=raw, simplified=plan.length_mm, clearance=c, simplified_clearance=c)
    return row


def _med(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def report(rows: list[dict], d_safe: float) -> str:
    groups: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        groups[r["planner"]].append(r)
    head = (f"{'planner':<16} {'n':>4} {'success':>7} {'first ms':>9} {'len/str':>8} "
            f"{'simpl/str':>9} {'viol raw':>8} {'viol simpl':>10}")
    lines = [head, "-" * len(head)]
    for name, g in groups.items():
        ok = [r for r in g if r["success"]]
        first = [1e3 * r["first_solution_s"] for r in g if r["first_solution_s"] is not None]
        lines.append(
            f"{name:<16} {len(g):>4} {len(ok) / len(g):>7.0%} {_med(first):>9.2f} "
            f"{_med([r['length'] / r['straight'] for r in ok]):>8.4f} "
            f"{_med([r['simplified'] / r['straight'] for r in ok]):>9.4f} "
            f"{sum(r['clearance'] < d_safe for r in ok):>8d} "
            f"{sum(r['simplified_clearance'] < d_safe for r in ok):>10d}"
        )
    # A* against the shortest valid path any planner found on each scene.
    best: dict[int, float] = {}
    astar: dict[int, float] = {}
    for r in rows:
        if not r["success"]:
            continue
        for key, cl in (("length", "clearance"), ("simplified", "simplified_clearance")):
            if r[cl] >= d_safe:
                best[r["scene"]] = min(best.get(r["scene"], math.inf), r[key])
        if r["planner"] == "astar":
            astar[r["scene"]] = r["simplified"]  # the path A* returns
    ratios = [astar[s] / best[s] for s in astar if s in best]
    if ratios:
        lines.append(
            f"\nastar / shortest valid path of any planner: median {_med(ratios):.4f}, "
            f"max {max(ratios):.4f}, within 3% on {np.mean(np.array(ratios) <= 1.03):.0%}")
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", type=int, default=30)
    p.add_argument("--budget", type=float, default=1.0, help="time budget per planner, s")
    p.add_argument("--size", type=float, default=100.0)
    p.add_argument("--kind", default="mixed")
    p.add_argument("--difficulty", default="difficult")
    p.add_argument("--d-safe", type=float, default=2.0)
    p.add_argument("--rows", default="results/peers/raw_rows.jsonl")
    args = p.parse_args()
    ompl = import_ompl()
    if ompl is None:
        return 2
    warm_up()
    rows = []
    for i in range(args.scenes):
        seed = EVAL_SEED_OFFSET + i
        scene = generate(ScenarioSpec(size=args.size, kind=args.kind,
                                      difficulty=args.difficulty, seed=seed))
        runs = [run_ours(scene, name, args.budget, i) for name in ("astar", "rrtstar")]
        runs += [run_ompl(ompl, scene, name, args.budget, args.d_safe, i) for name in OMPL_PLANNERS]
        for r in runs:
            rows.append({**r, "scene": seed, "straight": scene.straight_distance,
                         "budget_s": args.budget})
        print(f"\rscene {i + 1}/{args.scenes}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    out = Path(args.rows)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text("".join(json.dumps({**r, "config": vars(args)}) + "\n" for r in rows))
    tmp.replace(out)
    print(f"{args.scenes} scenes ({args.kind} {args.difficulty} {args.size:g} mm), budget "
          f"{args.budget} s, d_safe {args.d_safe} mm; rows -> {out}\n")
    print(report(rows, args.d_safe))
    return 0


if __name__ == "__main__":
    sys.exit(main())
