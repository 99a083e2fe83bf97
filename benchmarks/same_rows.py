"""Do two versions of nanonav fly the same rows? A fixed sample of benchmark rows, compared.

A restructuring must not change what is measured. This flies a fixed sample of the ``paper``,
``hard``, ``robust`` and ``swarm`` suites (every navigator of each suite, at least 200 rows per
suite) into ``OUT/<suite>/rows.jsonl`` with whichever nanonav is importable, so the same
command run from a worktree of an older commit and from the current tree gives two folders to
compare field by field (``--compare``):

    PYTHONPATH=/path/to/old/src .venv/bin/python benchmarks/same_rows.py --out /tmp/old
    .venv/bin/python benchmarks/same_rows.py --out /tmp/new
    .venv/bin/python benchmarks/same_rows.py --compare /tmp/old /tmp/new

Compared: every field of a row except those that depend on the clock or the code version
(``timing``, ``code``, and the wall-clock figures in ``info``, whose names end in ``_s``) and
the configuration hashes (``config_id``, ``planner_config``, which a restructuring may change
without changing a flight). Numbers must agree exactly (floats as JSON
writes them: to the last printed digit).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

#: Scenes per cell of each suite's sample, and the swarm sizes it keeps (128 costs minutes).
EPISODES = {"paper": 2, "hard": 5, "robust": 2, "swarm": 2}
SWARM_SIZES = (2, 8, 32)
IGNORED = ("timing", "code", "config_id", "planner_config")


def sample_suite(name: str) -> Any:
    from nanonav.bench.suites import get_suite

    suite = get_suite(name)
    cells = suite.cells
    if name == "swarm":
        cells = tuple(c for c in cells if dict(c.conditions).get("robots") in SWARM_SIZES)
    return replace(suite, cells=cells, episodes=EPISODES[name], figure_episodes=1)


def fly(out: Path, suites: list[str], workers: int) -> None:
    from nanonav.bench.run import run_suite

    for name in suites:
        summary = run_suite(sample_suite(name), out / name, workers=workers, progress=False)
        print(f"{name}: {summary.rows_written} rows in {summary.elapsed_s:.0f} s", flush=True)


def _rows(path: Path) -> dict[tuple, dict[str, Any]]:
    rows = {}
    for line in path.read_text().splitlines():
        if line.strip():
            row = json.loads(line)
            key = (row["cell"], row["planner"], row["scene_seed"], row["seed"])
            rows[key] = {k: v for k, v in row.items() if k not in IGNORED}
            info = rows[key].get("info")
            if isinstance(info, dict):
                rows[key]["info"] = {k: v for k, v in info.items() if not k.endswith("_s")}
    return rows


def _diff(a: Any, b: Any, where: str, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{where}.{k}: only in {'new' if k in b else 'old'}")
            else:
                _diff(a[k], b[k], f"{where}.{k}", out)
    elif a != b:
        out.append(f"{where}: {str(a)[:80]} != {str(b)[:80]}")


def compare(old: Path, new: Path) -> int:
    """Print the rows that differ; the number of suites with differences."""
    bad = 0
    for folder in sorted(p for p in old.iterdir() if (p / "rows.jsonl").is_file()):
        a, b = _rows(folder / "rows.jsonl"), _rows(new / folder.name / "rows.jsonl")
        diffs: list[str] = [f"missing in new: {k}" for k in a if k not in b]
        diffs += [f"missing in old: {k}" for k in b if k not in a]
        by_planner: dict[str, int] = {}
        for key in sorted(set(a) & set(b)):
            lines: list[str] = []
            _diff(a[key], b[key], "", lines)
            if lines:
                by_planner[key[1]] = by_planner.get(key[1], 0) + 1
                diffs += [f"{key}: {line}" for line in lines[:4]]
        planners = sorted({k[1] for k in a})
        print(f"{folder.name}: {len(a)} rows, {len(planners)} navigators "
              f"({', '.join(planners)}); {sum(by_planner.values())} rows differ {by_planner}")
        for line in diffs[:40]:
            print("   ", line)
        bad += bool(diffs)
    return bad


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="folder to fly the sample into")
    ap.add_argument("--suites", default="paper,hard,robust,swarm")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("OLD", "NEW"))
    args = ap.parse_args()
    if args.compare:
        sys.exit(1 if compare(*args.compare) else 0)
    if args.out is None:
        ap.error("--out or --compare is required")
    fly(args.out, args.suites.split(","), args.workers)


if __name__ == "__main__":
    main()
