"""Flown paths of one swarm-suite scene per swarm navigator (issue 14's figures).

Takes scene ``--scene`` of a ``swarm`` suite cell (default the first 32-robot swap scene on
simple 100 mm spheres: every pair must cross), writes it as ``OUT/swarm_scene.json`` and
flies it with each navigator exactly as the suite does (run seed ``run_seed(scene seed,
0)``), through ``nanonav plan SCENE --planner NAME --seed S --plot OUT/flown_NAME.png``: the
figure shows every robot's flight, a flight that stops short of its goal ended in a contact
or a timeout, and the title carries the swarm summary. The printed summaries are the suite's
row for that scene and navigator.

    .venv/bin/python benchmarks/swarm_figures.py --out results/swarm
"""

from __future__ import annotations

import argparse
from pathlib import Path

from nanonav.bench.suites import get_suite
from nanonav.bench.work import scene_for
from nanonav.cli import main as nanonav
from nanonav.world.seeds import run_seed

DEFAULT_CELL = "sphere/simple/100+robots=32+robot_layout=swap"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/swarm", help="folder for the scene and figures")
    ap.add_argument("--cell", default=DEFAULT_CELL, help="a swarm suite cell key")
    ap.add_argument("--scene", type=int, default=0, help="the cell's scene index (from 0)")
    ap.add_argument("--navigators", default="independent,prioritized,orca,sgidqn")
    args = ap.parse_args()
    suite = get_suite("swarm")
    cells = {c.key: c for c in suite.cells}
    if args.cell not in cells:
        raise SystemExit(f"--cell: {args.cell!r} is not a swarm suite cell (choose from "
                         f"{', '.join(cells)})")
    scene_seed = suite.seed_base + args.scene
    scene = scene_for(cells[args.cell], scene_seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "swarm_scene.json"
    scene.save(path)
    seed = run_seed(scene_seed, suite.seeds[0])
    print(f"{args.cell}, scene {args.scene} (seed {scene_seed}), run seed {seed}: {path}")
    for name in args.navigators.split(","):
        nanonav(["plan", str(path), "--planner", name, "--seed", str(seed),
                 "--plot", str(out / f"flown_{name}.png")])


if __name__ == "__main__":
    main()
