"""Issue 13's report: the guided navigators against the classical ones on the committed suites.

Reads the rows of ``results/paper``, ``results/hard``, ``results/robust`` (the suites, with
``gidqn``/``gdqn`` rows added by ``nanonav bench --planners ...``) and the guidance ablation
(``results/guided-ablation``), and writes ``results/guided/report.md``: the calm paper suite
(success, collisions, flown length over A*'s on the same scenes), the hard suite at ``map``
and mazes at ``local``, the robust suite against the best classical navigator at the same
knowledge level (Wilson 95% intervals; time to goal against ``replan``), the ablation and the
cost figures given with ``--cost FILE`` (the JSON lines of ``benchmarks/agents_eval.py``).

    python benchmarks/guided_report.py [--cost results/guided/cost.jsonl]
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections import defaultdict
from pathlib import Path

from nanonav.bench.metrics import wilson_interval
from nanonav.bench.report import render
from nanonav.bench.results import load_results

GUIDED = ("gidqn", "gdqn", "gidqn-bare", "gdqn-bare")
CLASSICAL = ("astar", "rrtstar", "apf", "greedy", "astar-ff", "replan", "dstar", "sipp")
ROOT = Path(__file__).resolve().parents[1] / "results"


def _by(rows: list[dict]) -> dict[tuple[str, str], list[dict]]:
    out: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        out[(r["cell"], r["planner"])].append(r)
    return out


def _rate(rows: list[dict]) -> tuple[float, float, float, int]:
    k = sum(bool(r["success"]) for r in rows)
    lo, hi = wilson_interval(k, len(rows))
    return k / max(len(rows), 1), lo, hi, len(rows)


def _succ(rows: list[dict]) -> str:
    if not rows:
        return "n/a"
    p, lo, hi, n = _rate(rows)
    return f"{100 * p:.1f} [{100 * lo:.1f}, {100 * hi:.1f}] (n={n})"


def _collisions(rows: list[dict]) -> str:
    if not rows:
        return "n/a"
    return f"{100 * sum(r['reason'] == 'collision' for r in rows) / len(rows):.1f}"


def _ratio(rows: list[dict], ref: list[dict], key: str = "path_length_mm") -> str:
    """Median over scenes both reached of ``key`` over the reference's."""
    best = {r["scene_seed"]: r[key] for r in ref if r["success"]}
    vals = [r[key] / best[r["scene_seed"]] for r in rows
            if r["success"] and r["scene_seed"] in best and best[r["scene_seed"]] > 0]
    return "n/a" if not vals else f"{statistics.median(vals):.3f}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def paper_section() -> str:
    res = load_results(ROOT / "paper")
    by = _by(res.rows)
    rows = []
    for cell in res.manifest["cells"]:
        astar = by.get((cell, "astar"), [])
        row = [cell]
        for p in GUIDED:
            got = by.get((cell, p), [])
            row += [_succ(got), _collisions(got), _ratio(got, astar)]
        rows.append(row)
    header = ["Cell"] + [f"{p} {m}" for p in GUIDED for m in ("success %", "coll. %",
                                                                "length / A*")]
    return ("## Calm: the paper suite\n\nSuccess % [Wilson 95%] (scenes), collisions %, and the "
            "median over scenes both reached of the flown length over A*'s flown length on the "
            "same scene. Targets: success >= 99.5% in every cell, length <= 1.05 x A*, "
            "collisions <= 0.5%.\n\n" + _table(header, rows))


def hard_section() -> str:
    res = load_results(ROOT / "hard")
    by = _by(res.rows)
    rows = []
    for cell in res.manifest["cells"]:
        row = [cell]
        for p in ("astar", "dqn", "idqn", *GUIDED):
            row.append(_succ(by.get((cell, p), [])))
        rows.append(row)
    robust = load_results(ROOT / "robust")
    rb = _by(robust.rows)
    maze = next(c for c in robust.manifest["cells"] if c.endswith("local") or "local" in c)
    rows.append([f"{maze} (robust suite)"] + [_succ(rb.get((maze, p), []))
                                              for p in ("dstar", "dqn", "idqn", *GUIDED)])
    header = ["Cell", "astar (dstar at local)", "dqn", "idqn", *GUIDED]
    return ("## Hard scenes\n\nSuccess % [95%] at `map` knowledge; the last row is the robust "
            "suite's mazes at `local` knowledge (A* cannot fly there: its column is `dstar`). "
            "Targets: maze and trap >= 98% at `map`, maze >= 90% at `local`.\n\n"
            + _table(header, rows))


def robust_section() -> str:
    res = load_results(ROOT / "robust")
    by = _by(res.rows)
    labels = res.manifest.get("cell_labels", {})
    rows = []
    for cell in res.manifest["cells"]:
        classical = {p: by.get((cell, p), []) for p in CLASSICAL if by.get((cell, p))}
        flying = {p: r for p, r in classical.items()
                  if not all(x["reason"] == "no_path" and x.get("info", {}).get("refused")
                             for x in r)}
        best = max(flying, key=lambda p: _rate(flying[p])[0]) if flying else None
        b = _rate(flying[best]) if best else None
        row = [labels.get(cell, cell), f"{best} {_succ(flying[best])}" if best else "n/a"]
        for p in ("gidqn", "gdqn"):
            got = by.get((cell, p), [])
            if not got:
                row += ["n/a", "n/a"]
                continue
            g = _rate(got)
            verdict = ("higher" if b and g[1] > b[2] else "lower" if b and g[2] < b[1]
                       else "overlap")
            row += [f"{_succ(got)} {verdict}", _ratio(got, by.get((cell, "replan"), []),
                                                      "time_s")]
        rows.append(row)
    header = ["Condition", "best classical", "gidqn", "gidqn time / replan", "gdqn",
              "gdqn time / replan"]
    return ("## Uncertain worlds: the robust suite\n\nSuccess % [95%] against the best "
            "classical navigator at the same knowledge level (by success; `greedy` counts as "
            "classical); `higher`/`lower`: the 95% intervals do not overlap. Time to goal: "
            "median over scenes both reached of the guided navigator's over `replan`'s. Target: "
            "at least the best classical everywhere, higher (non-overlapping) under movers, "
            "gates and Taylor-Green at `map`.\n\n" + _table(header, rows))


def ablation_section() -> str:
    folder = ROOT / "guided-ablation"
    if not (folder / "manifest.json").exists():
        return "## Ablation\n\nNot run."
    render(folder, figures=False)
    text = (folder / "report.md").read_text(encoding="utf-8")
    start = text.find("Guidance ablation")
    block = text[start:].split("\n\n", 2)
    how = ("`nanonav bench --suite guided-ablation --out runs/guided-ablation --workers 2 "
           "--train-steps 400000` (rows, manifest and training summary copied to "
           "`results/guided-ablation`): the `guided` preset with `gdqn`'s network, the cost to "
           "go moved between observation and reward, 3 training seeds per variant, 400k "
           "transitions per model (about 3 minutes; the shipped gdqn had 4.5 M), each flown "
           "bare on 50 held-out scenes per cell.")
    return "## Ablation\n\n" + how + "\n\n" + "\n\n".join(block[:2])


def cost_section(path: Path | None) -> str:
    if path is None or not path.exists():
        return "## Cost\n\nNot measured."
    rows = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line]
    table = [[r["agent"], r["setting"], f"{1e3 * r['median_alone_s']:.2f}",
              f"{1e3 * r['planning_time_per_path_s']:.3f}",
              f"{1e3 * r['decision_s_per_robot']:.4f}"] for r in rows]
    return ("## Cost\n\n`python benchmarks/agents_eval.py` (see the command in the notes): "
            "the median decision time of one path flown alone (guidance refresh included), and "
            "per path and per decision per robot in batches of 200. Targets: under 20 ms for one "
            "path alone at 100 mm, under 1 ms per decision per robot batched over 200.\n\n"
            + _table(["agent", "setting", "ms per path alone (median)",
                      "ms per path in a batch", "ms per decision per robot in a batch"],
                     table))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cost", type=Path, default=None)
    ap.add_argument("--notes", type=Path, default=ROOT / "guided" / "notes.md",
                    help="hand-written findings placed at the top of the report")
    args = ap.parse_args()
    parts = ["# Guided navigators (issue 13)"]
    if args.notes.exists():
        parts.append(args.notes.read_text(encoding="utf-8").strip())
    parts += [paper_section(), hard_section(), robust_section(), ablation_section(),
              cost_section(args.cost)]
    out = ROOT / "guided" / "report.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n\n".join(parts) + "\n", encoding="utf-8")
    print(out)


if __name__ == "__main__":
    main()
