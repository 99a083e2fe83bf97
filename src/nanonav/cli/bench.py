"""``nanonav bench``: run a benchmark suite into a results folder, then render its report."""

from __future__ import annotations

import argparse

from nanonav.bench.suites import SUITES
from nanonav.cli.options import EPISODES, STEPS, WORKERS, add_sensing


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench",
        help="run a benchmark suite (rows first, then tables and figures)",
        description="Run every planner of a suite on the same seeded evaluation scenes. "
        "Rows go to OUT/rows.jsonl as they finish; a rerun resumes, skipping finished rows.",
    )
    p.add_argument("--suite", default="quick", help=f"suite: {', '.join(SUITES)}")
    p.add_argument("--out", required=True, help="results folder (rows, manifest, report)")
    p.add_argument("--episodes", type=EPISODES, default=None,
                   help="scenes per cell (default: the suite's own)")
    p.add_argument("--planners", default=None,
                   help="comma-separated subset of the suite's planners (default: all)")
    p.add_argument("--executor", default="local", choices=("local", "ray"),
                   help="local process pool or Ray")
    p.add_argument("--workers", type=WORKERS, default=None,
                   help="worker processes (default: CPU count; 1 runs in this process)")
    p.add_argument("--address", default=None, help="Ray cluster address (--executor ray)")
    p.add_argument("--train-steps", type=STEPS, default=None,
                   help="ablation: training budget per model in environment steps")
    add_sensing(p, suite_default=True)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="write rows only, render nothing")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from nanonav.bench.report import render
    from nanonav.bench.run import run_suite
    from nanonav.bench.suites import get_suite
    from nanonav.world.files import FolderLock

    if args.episodes is not None and args.episodes < 1:
        raise ValueError(f"--episodes: must be >= 1, got {args.episodes}")
    planners = [p.strip() for p in args.planners.split(",") if p.strip()] if args.planners else None
    suite = get_suite(args.suite).with_options(episodes=args.episodes, planners=planners,
                                               knowledge=args.knowledge,
                                               sense_range_mm=args.sense_range)
    if suite.ablation is not None:
        from nanonav.bench.ablation import run_ablation

        summary = run_ablation(suite, args.out, train_steps=args.train_steps,
                               executor=args.executor, workers=args.workers,
                               address=args.address, progress=not args.no_progress)
    else:
        if args.train_steps is not None:
            raise ValueError("--train-steps: only the ablation suite trains models")
        summary = run_suite(suite, args.out, executor=args.executor, workers=args.workers,
                            address=args.address, progress=not args.no_progress)
    print(f"{suite.name}: {summary.rows_written} rows written, {summary.rows_skipped} already "
          f"there, {summary.elapsed_s:.1f} s -> {summary.out}/rows.jsonl")
    for name, why in sorted(summary.missing_planners.items()):
        print(f"  missing planner {name}: {why}")
    for cell, why in sorted(summary.missing_cells.items()):
        print(f"  missing cell {cell}: {why}")
    if not args.no_report:
        with FolderLock(args.out, "out"):  # as `nanonav report` renders it
            print(f"report: {render(args.out)}")
    return 0
