"""Speed of the closed-loop classical navigators (issue 12), beside the reference workload.

* ``dstar`` repair: the work after the sensors saw something new (blocking the new cells and
  the D* Lite search that follows), median over every repair of ``local`` flights on 100 mm
  scenes (mixed difficult and maze), with A* from scratch on the same sensed grid for scale;
* a whole ``local`` maze flight: total planning (every decision: sensing, grid update, search,
  smoothing, tracking) and the search alone;
* ``replan`` decision cost at 100 mm (``map`` knowledge, mixed difficult, ABC flow 0.6 v_max):
  the median decision and the median decision that replanned;
* ``sipp`` plan with 6 movers at 100 mm: the first plan of each flight (the mover table, the
  intervals and the search), and the flights' outcomes;
* ``sipp`` plan against the number of movers (6 to 1,000, the most a scene may hold) at 100 mm:
  the first plan's time, the safe-interval states it made and the time per state (the zone
  index keeps a node's intervals to the movers near it, so a state should not cost more with
  more movers; the plans themselves grow as the movers crowd the workspace).

    .venv/bin/python benchmarks/closed_loop.py [--scenes 5] [--movers 6,30,100,300,1000]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from nanonav.planners import make_planner, solve, warm_up
from nanonav.planners.closed_loop.dstar import DStarLite
from nanonav.planners.closed_loop.dstar import warm_up as dstar_warm_up
from nanonav.planners.closed_loop.sipp import SippConfig, SippGrid
from nanonav.planners.geometric.astar import AStarConfig
from nanonav.planners.grid import astar_search
from nanonav.world.conditions.draw import ConditionsSpec, generate_with
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.knowledge import view
from nanonav.world.physics import PhysicsParams
from nanonav.world.sensing import Sensing
from reference import reference_line


def _ms(xs: list[float]) -> str:
    if not xs:
        return "n/a"
    a = np.asarray(xs) * 1e3
    return (f"median {np.median(a):.2f} ms, p90 {np.percentile(a, 90):.2f} ms, "
            f"max {a.max():.2f} ms (n={len(a)})")


def dstar_figures(n: int) -> None:
    repairs: list[float] = []
    blocks: list[float] = []
    rerun: list[float] = []
    exp_d: list[int] = []
    exp_a: list[int] = []
    pending = {"t": 0.0, "on": False}
    block, plan = DStarLite.block, DStarLite.plan

    def timed_block(self, cells):
        tic = time.perf_counter()
        changed = block(self, cells)
        pending["t"] += time.perf_counter() - tic
        pending["on"] = pending["on"] or changed > 0
        return changed

    def timed_plan(self, start):
        tic = time.perf_counter()
        out = plan(self, start)
        took = time.perf_counter() - tic
        if pending["on"]:
            repairs.append(pending["t"] + took)
            blocks.append(pending["t"])
            exp_d.append(out.expanded)
            free = self.free.reshape(self.shape).astype(bool)
            s = int(np.ravel_multi_index(tuple(start), self.shape))
            tic = time.perf_counter()
            _, e, _, _ = astar_search(free, s, int(self.ints[2]), self.resolution,
                                      int(free.sum()) // 10)
            rerun.append(time.perf_counter() - tic)
            exp_a.append(e)
        pending.update(t=0.0, on=False)
        return out

    cases = [(kind, generate(ScenarioSpec(size=100.0, kind=kind, difficulty=diff, seed=seed)),
              seed) for kind, diff in (("mixed", "difficult"), ("maze", "simple"))
             for seed in range(n)]
    DStarLite.block, DStarLite.plan = timed_block, timed_plan
    try:  # instrumented flights: every repair timed, and A* rerun beside it
        for _, scene, seed in cases:
            solve(make_planner("dstar"), scene, seed=seed, sensing=Sensing("local"))
    finally:
        DStarLite.block, DStarLite.plan = block, plan
    flights = []  # the same flights again, untouched, for their planning totals
    for kind, scene, seed in cases:
        ref = solve(make_planner("astar"), scene, seed=seed, sensing=Sensing("map"))
        out = solve(make_planner("dstar"), scene, seed=seed, sensing=Sensing("local"))
        flights.append((kind, out, ref))
        if kind == "maze":  # the coarser grid (8x fewer nodes)
            out = solve(make_planner("dstar", resolution=2.0), scene, seed=seed,
                        sensing=Sensing("local"))
            flights.append(("maze at 2 mm", out, ref))
    print(f"dstar repair at 100 mm: {_ms(repairs)}; expansions median {np.median(exp_d):.0f}")
    print(f"  of which blocking the new cells (queueing their neighbours): {_ms(blocks)}")
    print(f"  A* from scratch on the same sensed grids: {_ms(rerun)}; expansions median "
          f"{np.median(exp_a):.0f}")
    for kind in ("mixed", "maze", "maze at 2 mm"):
        rows = [(o, r) for k, o, r in flights if k == kind]
        ok = sum(o.execution.success for o, _ in rows)
        plan_s = [o.plan.planning_time_s for o, _ in rows]
        search_s = [o.plan.info["search_time_s"] for o, _ in rows]
        both = [(o.execution.path_length_mm, r.execution.path_length_mm) for o, r in rows
                if o.execution.success and r.execution.success]
        ratio = statistics.median(a / b for a, b in both) if both else float("nan")
        print(f"dstar local {kind} 100 mm: {ok}/{len(rows)} reached the goal; planning per "
              f"flight median {statistics.median(plan_s):.3f} s (max {max(plan_s):.3f}), search "
              f"alone median {statistics.median(search_s):.3f} s; flown length / known-map "
              f"A*'s flown length median {ratio:.3f}")


def replan_figures(n: int) -> None:
    decisions, replans, ok = [], [], 0
    cond = ConditionsSpec(flow="abc", flow_speed=0.6)
    for seed in range(n):
        scene = generate_with(ScenarioSpec(size=100.0, kind="mixed", difficulty="difficult",
                                           seed=seed), cond)
        out = solve(make_planner("replan"), scene, seed=seed, sensing=Sensing("map"))
        ok += out.execution.success
        decisions.append(out.plan.info["decision_median_s"])
        replans.append(out.plan.info["replan_median_s"])
    print(f"replan decision cost at 100 mm (map, ABC 0.6): per-flight medians of every "
          f"decision {_ms(decisions)}; of decisions that replanned {_ms(replans)}; "
          f"{ok}/{n} reached the goal")


def sipp_figures(n: int) -> None:
    first, ok, hits = [], 0, 0
    cond = ConditionsSpec(movers=6)
    for seed in range(n):
        scene = generate_with(ScenarioSpec(size=100.0, kind="mixed", difficulty="medium",
                                           seed=seed), cond)
        grid = SippGrid(view(scene, "full").scene, AStarConfig(), SippConfig(), PhysicsParams())
        tic = time.perf_counter()
        grid.timed_path(scene.start_array, 0.0)
        first.append(time.perf_counter() - tic)
        out = solve(make_planner("sipp"), scene, seed=seed, sensing=Sensing("full"))
        ok += out.execution.success
        hits += out.execution.reason == "collision"
    print(f"sipp plan with 6 movers at 100 mm (mixed medium): {_ms(first)}; flights {ok}/{n} "
          f"reached the goal, {hits} collided")


def sipp_mover_figures(n: int, counts: list[int]) -> None:
    print("sipp first plan against the number of movers at 100 mm (mixed medium, movers of "
          "2 mm at 0.3 v_max):")
    for count in counts:
        times, states, found = [], [], 0
        for seed in range(n):
            scene = generate_with(ScenarioSpec(size=100.0, kind="mixed", difficulty="medium",
                                               seed=seed),
                                  ConditionsSpec(movers=count, mover_radius=2.0))
            grid = SippGrid(scene, AStarConfig(), SippConfig(), PhysicsParams())
            tic = time.perf_counter()
            found += grid.timed_path(scene.start_array, 0.0) is not None
            times.append(time.perf_counter() - tic)
            states.append(grid.states)
        per_state = statistics.median(t / s for t, s in zip(times, states, strict=True))
        print(f"  {count:>5} movers: plan {_ms(times)}; states median "
              f"{statistics.median(states):.0f}; {1e6 * per_state:.2f} us per state; "
              f"{found}/{n} found a plan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=5, help="scenes per figure")
    ap.add_argument("--movers", default="6,30,100,300,1000",
                    help="mover counts of the sipp scaling figure")
    ap.add_argument("--only", choices=("dstar", "replan", "sipp", "sipp-movers"),
                    default=None, help="print one figure only")
    args = ap.parse_args()
    warm_up()
    dstar_warm_up()
    solve(make_planner("sipp"), generate_with(ScenarioSpec(size=50.0, kind="sphere",
          difficulty="simple", seed=0), ConditionsSpec(movers=1)), seed=0, sensing=Sensing("full"))
    print(reference_line())
    figures = {"dstar": lambda: dstar_figures(args.scenes),
               "replan": lambda: replan_figures(args.scenes),
               "sipp": lambda: sipp_figures(args.scenes),
               "sipp-movers": lambda: sipp_mover_figures(
                   args.scenes, [int(c) for c in args.movers.split(",")])}
    for name, figure in figures.items():
        if args.only in (None, name):
            figure()
    print(reference_line())


if __name__ == "__main__":
    main()
