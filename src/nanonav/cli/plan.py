"""``nanonav plan SCENE --planner NAME``: plan a scene, fly the plan under the physics, report.

Every planner goes through :func:`nanonav.planners.solve`: classical plans are executed by the
tracking controller, learned planners fly closed-loop. ``--json`` prints the DESIGN.md object
(one line per planner with ``--planner all``); otherwise a table. ``--plot`` draws the scene
with each plan and its executed trajectory.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from nanonav.cli.options import BUDGET_S, SEED, TOLERANCE
from nanonav.planners import (
    Outcome,
    available_planners,
    make_planner,
    path_length,
    solve,
    warm_up,
)
from nanonav.world import PhysicsParams, Scene

#: Planners listed first by ``--planner all`` (the rest follow in name order).
_ORDER = ("astar", "rrtstar", "apf", "greedy", "dqn", "idqn")


def _load_learned() -> None:
    """Register the learned planners when the agents layer is importable (torch present)."""
    try:
        import nanonav.agents.planner  # noqa: F401  (registers dqn and idqn)
    except ImportError:
        pass


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="plan a scene and execute the plan under the physics")
    p.add_argument("scene", help="scene JSON file (nanonav.scene/1)")
    p.add_argument("--planner", default="astar",
                   help="astar, rrtstar, apf, greedy, dqn, idqn, or 'all' for a comparison")
    p.add_argument("--checkpoint", default=None,
                   help="model file for a learned planner (default: the shipped model)")
    p.add_argument("--no-shield", action="store_true",
                   help="learned planners: fly without the collision shield")
    p.add_argument("--tolerance", type=TOLERANCE, default=None, metavar="Q",
                   help="learned planners: near-greedy goal tie-break in Q units (default "
                   "0.2; 0 is the plain greedy policy)")
    p.add_argument("--seed", type=SEED, default=0, help="seed of the planner and the noise")
    p.add_argument("--budget", type=BUDGET_S, default=None,
                   help="planning time budget in seconds (anytime planners such as rrtstar)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--plot", default=None, metavar="PNG",
                   help="draw the scene with the plan and the executed path")
    p.set_defaults(func=run)


def result_object(outcome: Outcome) -> dict[str, Any]:
    """The DESIGN.md ``nanonav plan --json`` object of one outcome."""
    plan, ex = outcome.plan, outcome.execution
    return {
        "planner": plan.planner,
        "success": bool(ex.success),
        "reason": ex.reason,
        "path_length_mm": float(ex.path_length_mm),
        "plan_length_mm": path_length(plan.path),
        "planning_time_s": float(plan.planning_time_s),
        "nodes": int(plan.nodes),
        "waypoints": int(plan.waypoints),
        "steps": int(ex.steps),
        "energy_left": float(ex.energy_left),
        "plan": np.asarray(plan.path, dtype=float).tolist(),
        "path": np.asarray(ex.trajectory, dtype=float).tolist(),
    }


def _names(choice: str) -> list[str]:
    known = available_planners()
    if choice != "all":
        if choice not in known:
            raise ValueError(f"--planner: unknown planner {choice!r} "
                             f"(choose from {', '.join(known)}, or all)")
        return [choice]
    return [n for n in _ORDER if n in known] + sorted(set(known) - set(_ORDER))


def _learned_options(args: argparse.Namespace) -> dict[str, Any]:
    """``--checkpoint``, ``--no-shield`` and ``--tolerance`` as planner keyword arguments."""
    kwargs: dict[str, Any] = {}
    if args.checkpoint:
        kwargs["checkpoint"] = args.checkpoint
    if args.no_shield:
        kwargs["shield"] = False
    if args.tolerance is not None:
        if not args.tolerance >= 0.0:
            raise ValueError(f"--tolerance: must be >= 0 (Q units), got {args.tolerance}")
        kwargs["tolerance"] = args.tolerance
    return kwargs


_FLAGS = {"checkpoint": "--checkpoint", "shield": "--no-shield", "tolerance": "--tolerance"}


def _build(name: str, kwargs: dict[str, Any], many: bool):
    """The planner, or None (with a note on stderr) when ``all`` cannot load a learned one.
    ``kwargs`` are the learned planners' options; with ``all`` the others ignore them."""
    try:
        return make_planner(name, **kwargs)
    except TypeError:
        if not kwargs:
            raise
        if many:
            return make_planner(name)  # classical planners take no learned options
        flag = _FLAGS[next(iter(kwargs))]
        raise ValueError(f"{flag}: planner {name!r} does not take it "
                         "(only learned planners do)") from None
    except (ValueError, OSError) as exc:
        if not many:
            raise
        print(f"nanonav plan: skipping {name}: {exc}", file=sys.stderr)
        return None


def _table(rows: list[dict[str, Any]], straight: float) -> str:
    head = (f"{'planner':<9} {'success':<7} {'reason':<9} {'plan mm':>8} {'flown mm':>9} "
            f"{'x straight':>10} {'plan s':>8} {'nodes':>7} {'wayp':>5} {'steps':>6} "
            f"{'energy':>6}")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['planner']:<9} {('yes' if r['success'] else 'no'):<7} {r['reason']:<9} "
            f"{r['plan_length_mm']:>8.2f} {r['path_length_mm']:>9.2f} "
            f"{r['plan_length_mm'] / straight if straight > 0 else float('nan'):>10.3f} "
            f"{r['planning_time_s']:>8.3f} {r['nodes']:>7d} {r['waypoints']:>5d} "
            f"{r['steps']:>6d} {r['energy_left']:>6.3f}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if args.budget is not None and not args.budget > 0:
        raise ValueError(f"--budget: must be > 0 seconds, got {args.budget}")
    scene = Scene.load(args.scene)
    _load_learned()
    learned = _learned_options(args)
    names = _names(args.planner)
    many = len(names) > 1 or args.planner == "all"
    warm_up()  # numba's one-off start-up is not planning time
    outcomes: list[Outcome] = []
    for name in names:
        planner = _build(name, learned, many)
        if planner is None:
            continue
        outcomes.append(solve(planner, scene, seed=args.seed, physics=PhysicsParams(),
                              budget=args.budget))
    rows = [result_object(o) for o in outcomes]
    if args.json:
        for r in rows:
            print(json.dumps(r))
    else:
        print(f"scene {args.scene}: {scene.n_obstacles} obstacles, "
              f"start-goal {scene.straight_distance:.2f} mm")
        print(_table(rows, scene.straight_distance))
    if args.plot:
        from nanonav.viz.plots import plot_scene, save_figure

        paths: dict[str, Any] = {}
        for o in outcomes:
            paths[f"{o.plan.planner} plan"] = o.plan.path
            if len(o.execution.trajectory) > 1:
                paths[f"{o.plan.planner} flown"] = o.execution.trajectory
        save_figure(plot_scene(scene, paths, title=f"nanonav plan: {args.scene}"), args.plot)
        if not args.json:
            print(f"wrote {args.plot}")
    return 0
