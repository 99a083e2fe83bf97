"""Classical planners on the generated scenes: success, planning time, plan and flown lengths.

For every cell (kind x difficulty at 100 mm, and difficult mixed at 50 and 200 mm) it plans
``--scenes`` evaluation scenes with each planner, flies every plan with the tracking controller
under the default physics (:func:`nanonav.planners.solve`), and records one raw row per
(planner, scene): first the rows (``--rows`` JSONL, with the config and the code version), then
the tables are made from those rows only.

Printed per cell and planner: plan success, flown success, planning time median and p95 (ms),
plan length / straight line (median), flown / plan length (median and max), nodes and
waypoints (median), and plans closer than d_safe to an obstacle under the exact test
(violations). Then, over all scenes: A*'s plan length against the shortest plan any planner
found on that scene.

    .venv/bin/python benchmarks/planners.py --scenes 20 --rrt-budget 1.0
    .venv/bin/python benchmarks/planners.py --scenes 5 --families   # also porous/fibre/maze/trap

The full run of the issue (100 scenes per cell, RRT* at 1 s) takes about half an hour here.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from nanonav.planners import make_planner, solve, warm_up
from nanonav.world import PhysicsParams, ScenarioSpec, generate
from nanonav.world.generators import EVAL_SEED_OFFSET
from nanonav.world.geometry import path_clearance
from reference import reference_line

PLANNERS = ("astar", "rrtstar", "apf")
KINDS = ("rect", "sphere", "mixed")
DIFFICULTIES = ("simple", "medium", "difficult")
FAMILIES = ("porous", "fibre", "maze", "trap")


def cells(families: bool) -> list[tuple[float, str, str]]:
    """(size, kind, difficulty) of every benchmark cell."""
    out = [(100.0, k, d) for k in KINDS for d in DIFFICULTIES]
    out += [(50.0, "mixed", "difficult"), (200.0, "mixed", "difficult")]
    if families:
        out += [(100.0, f, "difficult") for f in FAMILIES]
    return out


def code_version() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_rows(args: argparse.Namespace) -> list[dict]:
    """Plan and fly every (cell, scene, planner); one raw row each."""
    physics = PhysicsParams()
    planners = {name: make_planner(name) for name in args.planners}
    version = code_version()
    rows = []
    for size, kind, difficulty in cells(args.families):
        for i in range(args.scenes):
            seed = EVAL_SEED_OFFSET + i
            scene = generate(ScenarioSpec(size=size, kind=kind, difficulty=difficulty,
                                          seed=seed))
            for name, planner in planners.items():
                budget = args.rrt_budget if name == "rrtstar" else None
                out = solve(planner, scene, seed=i, physics=physics, budget=budget)
                plan, ex = out.plan, out.execution
                rows.append({
                    "planner": name, "size": size, "kind": kind, "difficulty": difficulty,
                    "scene_seed": seed, "seed": i, "budget_s": budget,
                    "plan_success": plan.success, "plan_reason": plan.reason,
                    "planning_time_s": plan.planning_time_s, "plan_length_mm": plan.length_mm,
                    "straight_mm": scene.straight_distance, "nodes": plan.nodes,
                    "waypoints": plan.waypoints,
                    "plan_clearance_mm": path_clearance(plan.path, scene.obstacles(),
                                                        scene.size) if plan.success else None,
                    "first_solution_time_s": plan.info.get("first_solution_time_s"),
                    "resolution_mm": plan.info.get("resolution_mm"),
                    "flown_success": ex.success, "flown_reason": ex.reason,
                    "flown_length_mm": ex.path_length_mm, "steps": ex.steps,
                    "energy_left": ex.energy_left, "flown_min_clearance_mm": ex.min_clearance_mm,
                    "code": version,
                })
            print(f"\r{kind:>7} {difficulty:>9} {size:5.0f} mm: {i + 1}/{args.scenes}",
                  end="", file=sys.stderr, flush=True)
        print(file=sys.stderr)
    return rows


def _med(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def _p95(values: list[float]) -> float:
    return float(np.percentile(values, 95)) if values else float("nan")


def table(rows: list[dict], d_safe: float) -> str:
    """The per-cell, per-planner table, made from the raw rows only."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["size"], r["kind"], r["difficulty"], r["planner"])].append(r)
    head = (f"{'cell':<24} {'planner':<8} {'n':>4} {'plan ok':>7} {'flown ok':>8} "
            f"{'t med ms':>8} {'t p95 ms':>8} {'len/str':>7} {'flown/plan':>10} "
            f"{'max f/p':>7} {'nodes':>7} {'wayp':>5} {'viol':>4}")
    lines = [head, "-" * len(head)]
    for (size, kind, diff, name), g in groups.items():
        ok = [r for r in g if r["plan_success"]]
        t = [1e3 * r["planning_time_s"] for r in g]
        ratio = [r["plan_length_mm"] / r["straight_mm"] for r in ok]
        flown = [r["flown_length_mm"] / r["plan_length_mm"] for r in ok if r["flown_success"]]
        viol = sum(r["plan_clearance_mm"] < d_safe for r in ok)
        lines.append(
            f"{f'{kind} {diff} {size:.0f}mm':<24} {name:<8} {len(g):>4} "
            f"{len(ok) / len(g):>7.0%} {np.mean([r['flown_success'] for r in g]):>8.0%} "
            f"{_med(t):>8.1f} {_p95(t):>8.1f} {_med(ratio):>7.3f} {_med(flown):>10.4f} "
            f"{max(flown, default=float('nan')):>7.4f} {_med([r['nodes'] for r in ok]):>7.0f} "
            f"{_med([r['waypoints'] for r in ok]):>5.0f} {viol:>4d}"
        )
    return "\n".join(lines)


def best_comparison(rows: list[dict]) -> str:
    """A*'s plan length against the shortest plan of any planner on the same scene."""
    by_scene: dict[tuple, dict[str, float]] = defaultdict(dict)
    for r in rows:
        if r["plan_success"]:
            by_scene[(r["size"], r["kind"], r["difficulty"], r["scene_seed"])][r["planner"]] = (
                r["plan_length_mm"])
    lines = []
    for name in sorted({r["planner"] for r in rows}):
        ratios = [v[name] / min(v.values()) for v in by_scene.values() if name in v]
        if ratios:
            within = np.mean(np.array(ratios) <= 1.03)
            lines.append(f"{name:<8} plan / best plan on the scene: median {_med(ratios):.4f}, "
                         f"p95 {_p95(ratios):.4f}, max {max(ratios):.4f}, within 3%: {within:.0%}")
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", type=int, default=100, help="scenes per cell")
    p.add_argument("--rrt-budget", type=float, default=1.0, help="RRT* time budget, s")
    p.add_argument("--planners", nargs="+", default=list(PLANNERS), help="planner names")
    p.add_argument("--families", action="store_true", help="add porous/fibre/maze/trap cells")
    p.add_argument("--rows", default="results/planners/raw_rows.jsonl",
                   help="where the raw rows go (JSONL)")
    args = p.parse_args()
    warm_up()  # numba's one-off start-up is not planning time
    print(reference_line())
    t0 = time.perf_counter()
    rows = run_rows(args)
    out = Path(args.rows)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    meta = {"config": vars(args), "python": platform.python_version(),
            "machine": platform.machine(), "seconds": time.perf_counter() - t0}
    tmp.write_text("".join(json.dumps({**r, "meta": meta}) + "\n" for r in rows))
    tmp.replace(out)
    print(f"{len(rows)} rows -> {out} ({meta['seconds']:.0f} s; {args.scenes} scenes per cell, "
          f"RRT* budget {args.rrt_budget} s)\n")
    print(table(rows, PhysicsParams().d_safe))
    print()
    print(best_comparison(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
