"""Swarm figures (issue 14): the swarm navigators on held-out generated swarm scenes.

Per (K, navigator): all-reached rate, per-robot success, robot-robot collisions (robots whose
flight ended touching another), makespan, the sum of flown lengths over the sum of the
robots' single-robot A* plan lengths, and compute per decision per robot (the navigator's
planning and decision time over the robots' physics steps; tracking is execution and is not
counted, the simulator's lockstep flight neither). Scenes: ``sphere``/``simple`` of
``--size`` mm with ``--robots`` robots (radius 0.5 mm) placed by the generator's rules, test
seeds from ``EVAL_SEED_OFFSET``.

    .venv/bin/python benchmarks/swarm.py --robots 32 --scenes 20 --size 100
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from nanonav.planners import fly_swarm, make_planner, warm_up
from nanonav.planners.swarm.summary import swarm_summary
from nanonav.world.conditions.draw import ConditionsSpec, generate_with
from nanonav.world.generators import ScenarioSpec
from nanonav.world.seeds import EVAL_SEED_OFFSET


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=32)
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--size", type=float, default=100.0)
    ap.add_argument("--difficulty", default="simple")
    ap.add_argument("--navigators", default="independent,prioritized,orca")
    ap.add_argument("--layout", default="random", choices=("random", "swap"))
    ap.add_argument("--flow", default="none", help="a ConditionsSpec flow (speed 0.3 v_max)")
    args = ap.parse_args()
    warm_up()
    names = args.navigators.split(",")
    navs = {n: make_planner(n) for n in names}
    rows: dict[str, list[dict]] = {n: [] for n in names}
    for s in range(args.scenes):
        spec = ScenarioSpec(size=args.size, kind="sphere", difficulty=args.difficulty,
                            seed=EVAL_SEED_OFFSET + s)
        scene = generate_with(spec, ConditionsSpec(
            robots=args.robots, robot_layout=args.layout, flow=args.flow,
            flow_speed=0.3 if args.flow != "none" else 0.0))
        base = None
        for n in names:
            tic = time.perf_counter()
            out = fly_swarm(navs[n], scene, 0)
            wall = time.perf_counter() - tic
            if base is None:  # single-robot A* plan lengths (independent's plans)
                ind = out if n == "independent" else fly_swarm(navs.get(
                    "independent", make_planner("independent")), scene, 0)
                base = sum(o.plan.length_mm for o in ind)
            summ = swarm_summary(out)
            steps = sum(o.execution.steps for o in out)
            rows[n].append({**summ, "wall_s": wall,
                            "success": summ["reached"] / summ["robots"],
                            "ratio": summ["flown_mm"] / base,
                            "think_ms": 1e3 * sum(o.plan.planning_time_s for o in out) / steps})
    print(f"K={args.robots} size={args.size:g} {args.difficulty} layout={args.layout} "
          f"flow={args.flow} scenes={args.scenes}")
    for n in names:
        r = rows[n]
        agg = {
            "navigator": n,
            "all_reached": float(np.mean([x["all_reached"] for x in r])),
            "robot_success": float(np.mean([x["success"] for x in r])),
            "robot_collisions_mean": float(np.mean([x["robot_collisions"] for x in r])),
            "scenes_with_collision": int(sum(x["robot_collisions"] > 0 for x in r)),
            "makespan_s_median": float(np.median([x["makespan_s"] for x in r])),
            "length_ratio_mean": float(np.mean([x["ratio"] for x in r])),
            "think_ms_per_robot_step": float(np.mean([x["think_ms"] for x in r])),
            "wall_s_mean": float(np.mean([x["wall_s"] for x in r])),
        }
        print(json.dumps(agg))
        print(f"| {args.robots} | {args.layout} | {args.flow} | {n} | {agg['all_reached']:.0%} | "
              f"{agg['robot_success']:.1%} | {agg['robot_collisions_mean']:.2f} "
              f"({agg['scenes_with_collision']}/{len(r)}) | {agg['makespan_s_median']:.0f} | "
              f"{agg['length_ratio_mean']:.3f} | {agg['think_ms_per_robot_step']:.3f} |")


if __name__ == "__main__":
    main()
