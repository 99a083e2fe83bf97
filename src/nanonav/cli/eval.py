"""``nanonav eval CHECKPOINT``: score a trained agent on unseen generated scenes."""

from __future__ import annotations

import argparse
import json
import time

from nanonav.cli import UsageError
from nanonav.cli.options import BATCH, EPISODES, GENERATE_SIZE, SEED, TOLERANCE


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval", help="evaluate a trained agent on unseen scenes",
                       description="Greedy rollouts on scenes whose seeds are disjoint from "
                       "every training seed; success with its Wilson 95%% interval, failure "
                       "reasons, executed path length and planning time per path.")
    p.add_argument("checkpoint", help="model file (model.pt / checkpoint.pt) or a shipped "
                   "model name (dqn, idqn)")
    p.add_argument("--size", type=GENERATE_SIZE, default=100.0, help="workspace side L in mm")
    p.add_argument("--kind", default="mixed", help="scene family")
    p.add_argument("--difficulty", default="difficult", help="simple, medium or difficult")
    p.add_argument("--episodes", type=EPISODES, default=100, help="number of unseen scenes")
    p.add_argument("--seed", type=SEED, default=0, help="evaluation seed (picks the scenes)")
    p.add_argument("--batch", type=BATCH, default=200, help="scenes rolled out at once")
    p.add_argument("--split", choices=("test", "validation"), default="test",
                   help="test: seeds from EVAL_SEED_OFFSET up (report these); validation: "
                   "seeds just below it (compare settings on these, never on test)")
    p.add_argument("--no-shield", action="store_true",
                   help="the bare policy, without the collision shield of the planners")
    p.add_argument("--tolerance", type=TOLERANCE, default=None, metavar="Q",
                   help="near-greedy goal tie-break in Q units (default: the planners', "
                   "0.2; 0 is the plain greedy policy)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_eval)


def _eval(args: argparse.Namespace) -> int:
    from nanonav.agents.acting import TOLERANCE_DEFAULT
    from nanonav.agents.evaluate import eval_scenes, evaluate
    from nanonav.agents.planner import LearnedPlanner

    if args.episodes < 1:
        raise UsageError(f"--episodes: must be >= 1, got {args.episodes}")
    tolerance = TOLERANCE_DEFAULT if args.tolerance is None else args.tolerance
    if not tolerance >= 0.0:
        raise UsageError(f"--tolerance: must be >= 0 (Q units), got {args.tolerance}")
    planner = LearnedPlanner.from_checkpoint(args.checkpoint, shield=not args.no_shield,
                                             tolerance=tolerance)
    t = time.perf_counter()
    scenes = eval_scenes(args.size, args.kind, args.difficulty, args.episodes, args.seed,
                         args.split)
    gen_s = time.perf_counter() - t
    setting = {"size": args.size, "kind": args.kind, "difficulty": args.difficulty,
               "seed": args.seed, "split": args.split, "checkpoint": args.checkpoint,
               "shield": not args.no_shield, "tolerance": tolerance}
    report = evaluate(planner, scenes, seed=args.seed, batch_size=args.batch, setting=setting)
    if args.json:
        print(json.dumps({**report.to_dict(), "scene_generation_s": round(gen_s, 3)}))
    else:
        print(report.summary())
    return 0
