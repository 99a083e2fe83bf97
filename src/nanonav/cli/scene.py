"""``nanonav scene generate|show``: make scene files from the seeded generators."""

from __future__ import annotations

import argparse
import json

from nanonav.cli.options import GENERATE_SIZE, SEED
from nanonav.world import ScenarioSpec, Scene, families, generate
from nanonav.world.generators import DIFFICULTIES


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scene", help="generate or inspect scene files")
    ssub = p.add_subparsers(dest="scene_command", required=True, parser_class=type(p))
    g = ssub.add_parser("generate", help="generate a scene from a seeded scenario spec")
    g.add_argument("--size", type=GENERATE_SIZE, default=100.0,
                   help=f"workspace side L in mm, {GENERATE_SIZE.describe()}")
    g.add_argument("--kind", default="mixed", help=f"scene family: {', '.join(families())}")
    g.add_argument("--difficulty", default="difficult", help=", ".join(DIFFICULTIES))
    g.add_argument("--seed", type=SEED, default=0, help="scene seed (same seed, same scene)")
    g.add_argument("-o", "--out", required=True, help="output JSON file")
    g.set_defaults(func=_generate)
    s = ssub.add_parser("show", help="validate a scene file and print a summary")
    s.add_argument("scene", help="scene JSON file")
    s.set_defaults(func=_show)


def _generate(args: argparse.Namespace) -> int:
    spec = ScenarioSpec(size=args.size, kind=args.kind, difficulty=args.difficulty, seed=args.seed)
    scene = generate(spec)
    scene.save(args.out)
    print(
        f"wrote {args.out}: {spec.kind} {spec.difficulty} {spec.size:g} mm, "
        f"{scene.n_obstacles} obstacles, start-goal {scene.straight_distance:.1f} mm"
    )
    return 0


def _show(args: argparse.Namespace) -> int:
    scene = Scene.load(args.scene)
    print(
        json.dumps(
            {
                "size": scene.size,
                "spheres": len(scene.spheres),
                "boxes": len(scene.boxes),
                "start": scene.start,
                "goal": scene.goal,
                "straight_distance_mm": round(scene.straight_distance, 3),
                "meta": scene.meta,
            }
        )
    )
    return 0
