"""``nanonav train``: train a ``dqn`` or ``idqn`` agent (see :mod:`nanonav.agents.train`)."""

from __future__ import annotations

import argparse
import json

from nanonav.cli import UsageError
from nanonav.cli.options import CHECKPOINT_EVERY_S, MINUTES, N_ENVS, SEED, STEPS, THREADS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train a learned planner (dqn or idqn)",
                       description="Train a DQN/IDQN agent on generated scenes. Writes "
                       "config.json, metrics.jsonl, checkpoint.pt and model.pt into --out.")
    p.add_argument("--algo", choices=("dqn", "idqn"), default="idqn", help="which agent")
    p.add_argument("--preset", default="default",
                   help="settings: a shipped preset (default, paper) or a YAML file")
    p.add_argument("--steps", type=STEPS, default=None, help="budget in env transitions")
    p.add_argument("--minutes", type=MINUTES, default=None, help="budget in wall-clock minutes")
    p.add_argument("--seed", type=SEED, default=0, help="master seed (same seed, same run)")
    p.add_argument("--out", required=True, help="run folder, e.g. runs/idqn")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out from its last checkpoint")
    p.add_argument("--n-envs", type=N_ENVS, default=None, help="override env.n_envs")
    p.add_argument("--threads", type=THREADS, default=None, help="override torch_threads")
    p.add_argument("--checkpoint-every", type=CHECKPOINT_EVERY_S, default=None,
                   help="seconds between checkpoints (override)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--print-config", action="store_true",
                   help="print the resolved settings (JSON) and exit without training")
    p.set_defaults(func=_train)


def _train(args: argparse.Namespace) -> int:
    import dataclasses

    from nanonav.agents.train import Budget, config_from_preset, train

    if args.steps is None and args.minutes is None and not args.print_config:
        raise UsageError("give a budget: --steps N or --minutes M")
    config = config_from_preset(args.preset, args.algo, args.seed)
    if args.n_envs is not None:
        if args.n_envs < 1:
            raise UsageError(f"--n-envs: must be >= 1, got {args.n_envs}")
        config = dataclasses.replace(config, env=dataclasses.replace(config.env,
                                                                      n_envs=args.n_envs))
    if args.threads is not None:
        config = dataclasses.replace(config, torch_threads=max(1, args.threads))
    if args.checkpoint_every is not None:
        config = dataclasses.replace(config, checkpoint_every_s=args.checkpoint_every)
    if args.print_config:
        print(json.dumps({"preset": args.preset, **config.to_dict()}, indent=2))
        return 0
    budget = Budget(steps=args.steps, minutes=args.minutes)
    result = train(config, budget, args.out, resume=args.resume, progress=not args.no_progress)
    print(json.dumps({"out": str(result.out), "transitions": result.transitions,
                      "updates": result.updates, "episodes": result.episodes,
                      "elapsed_s": round(result.elapsed_s, 1),
                      "success_rate_last200": round(result.success_rate, 4),
                      "stage": result.stage, "model": str(result.out / "model.pt")}))
    return 0
