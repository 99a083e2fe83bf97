"""Shipped (or given) learned planners against A* on the same unseen scenes, per setting.

For each setting (size, kind, difficulty) it generates ``--episodes`` evaluation scenes (seeds
from EVAL_SEED_OFFSET upward, never used in training), flies them with each agent in batches
(the one flight loop), flies A*'s plans under the same physics, and prints success (Wilson 95%),
collision/timeout/energy rates, mean executed path over scenes both solved divided by A*'s,
the median planning time per path alone (``--alone`` scenes planned one at a time) and per
path in one batch of ``--batch`` scenes.

    python benchmarks/agents_eval.py --episodes 500 --agents idqn dqn --modes bare planner
    python benchmarks/agents_eval.py --settings 100:mixed:difficult 50:mixed:difficult
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from nanonav.agents.filters import SHIELD_DEFAULT, TOLERANCE_DEFAULT
from nanonav.agents.planner import LearnedPlanner
from nanonav.bench.metrics import eval_summary
from nanonav.planners import fly, make_planner, solve
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.seeds import SEED_STRIDE, eval_seeds
from reference import reference_line

MODES = {
    "bare": {"shield": False, "tolerance": 0.0},
    "shield": {"shield": True, "tolerance": 0.0},
    "planner": {"shield": SHIELD_DEFAULT, "tolerance": TOLERANCE_DEFAULT},
    "registered": None,  # the registry's own defaults (make_planner(name)): gidqn, gdqn ...
}
ALL = [f"100:{k}:{d}" for k in ("rect", "sphere", "mixed")
       for d in ("simple", "medium", "difficult")] + ["50:mixed:difficult", "200:mixed:difficult"]


def evaluate(planner, scenes: list, seed: int, batch: int) -> dict:
    """Fly ``scenes`` in batches through the one flight loop; the ``nanonav eval`` summary plus
    the per-scene rows."""
    rows = []
    for lo in range(0, len(scenes), batch):
        chunk = scenes[lo:lo + batch]
        outs = fly(planner, chunk, [seed * SEED_STRIDE + lo + i for i in range(len(chunk))])
        rows += [{"success": o.execution.success, "reason": o.execution.reason,
                  "path_length_mm": o.execution.path_length_mm,
                  "straight_distance_mm": sc.straight_distance,
                  "decisions": -(-o.execution.steps // planner.env_settings.decision_interval),
                  "timing": {"planning_time_s": o.plan.planning_time_s}}
                 for sc, o in zip(chunk, outs, strict=True)]
    return {**eval_summary(planner.name, rows, batch=batch, setting={}), "rows": rows}


def median_time_alone(planner, scenes: list, seed: int) -> float:
    """Median planning time (s) of one scene flown on its own."""
    return float(np.median([solve(planner, s, seed=seed + i).plan.planning_time_s
                            for i, s in enumerate(scenes)]))


def astar_paths(scenes: list, seed: int) -> list[float | None]:
    """A*'s executed path length per scene (None where its execution failed)."""
    planner = make_planner("astar")
    out = []
    for i, s in enumerate(scenes):
        ex = solve(planner, s, seed=seed + i).execution
        out.append(ex.path_length_mm if ex.success else None)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", nargs="+", default=["idqn", "dqn"],
                    help="shipped names or checkpoint paths")
    ap.add_argument("--settings", nargs="+", default=ALL, help="SIZE:KIND:DIFFICULTY ...")
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--batch", type=int, default=200)
    ap.add_argument("--split", choices=("test", "validation"), default="test")
    ap.add_argument("--alone", type=int, default=50, help="scenes timed one at a time")
    ap.add_argument("--no-astar", action="store_true")
    ap.add_argument("--modes", nargs="+", choices=sorted(MODES), default=["bare", "planner"],
                    help="bare: greedy argmax alone; shield: + collision shield; planner: "
                    "+ shield + goal tie-break (what the registered planners do)")
    ap.add_argument("--jsonl", default=None, help="also append one JSON row per result here")
    args = ap.parse_args(argv)
    print(reference_line())
    planners = [make_planner(a) if MODES[m] is None else
                LearnedPlanner.from_checkpoint(a, **MODES[m])
                for a in args.agents for m in args.modes]
    names = [f"{Path(a).stem}:{m}" for a in args.agents for m in args.modes]
    print(f"{'setting':24} {'agent':12} {'succ%':>6} {'ci95':>11} {'col%':>5} {'tout%':>5} "
          f"{'en%':>4} {'path/A*':>8} {'path/L2':>8} {'ms alone':>9} {'ms batch':>9} "
          f"{'ms/dec':>8}")
    for setting in args.settings:
        size, kind, diff = setting.split(":")
        t = time.perf_counter()
        scenes = [generate(ScenarioSpec(size=float(size), kind=kind, difficulty=diff, seed=s))
                  for s in eval_seeds(args.episodes, args.seed, args.split)]
        gen_s = time.perf_counter() - t
        ref = [None] * len(scenes) if args.no_astar else astar_paths(scenes, args.seed)
        for name, p in zip(names, planners, strict=True):
            solve(p, scenes[0], seed=0)  # warm-up (JIT, allocator)
            rep = evaluate(p, scenes, seed=args.seed, batch=args.batch)
            alone = median_time_alone(p, scenes[: args.alone], seed=args.seed)
            ratios = [r["path_length_mm"] / a for r, a in zip(rep["rows"], ref, strict=True)
                      if r["success"] and a is not None]
            ratio = statistics.fmean(ratios) if ratios else float("nan")
            # The batch's decision time per robot and decision (each path's share over its
            # decisions): what one more robot in a batch costs.
            per_decision = statistics.fmean(r["timing"]["planning_time_s"] / max(r["decisions"], 1)
                                            for r in rep["rows"])
            lo, hi = rep["success_ci95"]
            print(f"{setting:24} {name:12} {100 * rep['success']:6.1f} "
                  f"{100 * lo:5.1f}-{100 * hi:5.1f} {100 * rep['collision']:5.1f} "
                  f"{100 * rep['timeout']:5.1f} {100 * rep['energy']:4.1f} {ratio:8.3f} "
                  f"{rep['mean_path_ratio'] or float('nan'):8.3f} {1e3 * alone:9.2f} "
                  f"{1e3 * rep['planning_time_per_path_s']:9.3f} "
                  f"{1e3 * per_decision:8.3f}", flush=True)
            if args.jsonl:
                with open(args.jsonl, "a", encoding="utf-8") as fh:
                    rep.pop("rows")
                    row = {**rep, "agent": name, "setting": setting,
                           "path_vs_astar": ratio, "median_alone_s": alone,
                           "decision_s_per_robot": per_decision,
                           "astar_success": float(np.mean([a is not None for a in ref])),
                           "scene_generation_s": gen_s}
                    fh.write(json.dumps(row) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
