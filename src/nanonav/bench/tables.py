"""Tables laid out like the NP-IDQN paper's, rendered from aggregated results.

Tables 3-5 (one per obstacle kind: rows level x planner), Table 6 (difficult mixed scenes per
workspace size, with the IDQN-vs-DQN time- and node-reduction rates), Table 1 (the ablation:
TAR, PFR, CR as mean ± sd over training seeds), the ``hard`` matrices (success and executed
length over the best known path, family x planner) and one long table of every cell. Each
table renders as Markdown (formatted, with a *paper* column beside ours where the paper has
a figure) and as CSV (raw numbers).

Published figures come from :data:`PAPER`. The NP-IDQN paper's tables could not be found in
the reference material available when this was written, so :data:`PAPER` is empty and every
*paper* column reads ``n/a``; add the numbers there to fill them. The paper's headline ranges
(:data:`PAPER_SUMMARY`) are quoted in the report's note instead.
"""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

from nanonav.bench import metrics
from nanonav.bench.metrics import CellStats
from nanonav.bench.results import Results
from nanonav.bench.suites import KINDS, LEVELS, PLANNER_LABELS

#: Published figures keyed by (table, cell or variant, planner, metric); none found yet.
PAPER: dict[tuple[str, str, str, str], float] = {}
#: The paper's headline figures, as quoted in the project brief (ranges over its settings).
PAPER_SUMMARY = {
    "idqn_success": (0.915, 0.974),
    "dqn_success": (0.508, 0.88),
    "planning_time_s": (4.0, 5.0),
}
PAPER_NOTE = (
    "The NP-IDQN paper's per-table numbers could not be found in the reference material "
    "available to this project, so every *paper* column reads n/a (they can be added to "
    "`PAPER` in `nanonav/bench/tables.py`). Its headline figures, as quoted in the project "
    "brief, are ranges over its settings: IDQN {i0:.1f}-{i1:.1f}% success against "
    "{d0:.1f}-{d1:.0f}% for a plain DQN, at {t0:g}-{t1:g} s of planning per path; compare them "
    "with the success and planning-time columns of the tables below."
).format(i0=100 * PAPER_SUMMARY["idqn_success"][0], i1=100 * PAPER_SUMMARY["idqn_success"][1],
         d0=100 * PAPER_SUMMARY["dqn_success"][0], d1=100 * PAPER_SUMMARY["dqn_success"][1],
         t0=PAPER_SUMMARY["planning_time_s"][0], t1=PAPER_SUMMARY["planning_time_s"][1])
NA = "n/a"


@dataclass
class Table:
    """A rendered table: formatted cells for Markdown, raw values for CSV."""

    name: str
    title: str
    header: list[str]
    rows: list[list[str]] = field(default_factory=list)
    raw: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        lines = [f"### {self.title}", ""]
        lines.append("| " + " | ".join(self.header) + " |")
        lines.append("|" + "|".join("---" for _ in self.header) + "|")
        lines += ["| " + " | ".join(r) + " |" for r in self.rows]
        lines += [""] + [f"{n}" for n in self.notes]
        return "\n".join(lines).rstrip() + "\n"

    def csv(self) -> str:
        buf = io.StringIO()
        keys = list(dict.fromkeys(k for r in self.raw for k in r))
        w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
        w.writeheader()
        for r in self.raw:
            w.writerow({k: _csv_value(r.get(k)) for k in keys})
        return buf.getvalue()


def _csv_value(v: Any) -> Any:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return "" if v is None else v


# ------------------------------------------------------------------ formatting


def pct(x: float) -> str:
    return NA if not _ok(x) else f"{100 * x:.1f}"


def num(x: float, digits: int = 1) -> str:
    return NA if not _ok(x) else f"{x:.{digits}f}"


def ms(seconds: float) -> str:
    return NA if not _ok(seconds) else f"{1000 * seconds:.1f}"


def success_text(s: CellStats) -> str:
    return f"{pct(s.success_rate)} [{pct(s.success_lo)}, {pct(s.success_hi)}]"


def _ok(x: Any) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


def paper(table: str, where: str, planner: str, metric: str) -> str:
    v = PAPER.get((table, where, planner, metric))
    return NA if v is None else f"{v:g}"


def label(planner: str) -> str:
    return PLANNER_LABELS.get(planner, planner)


def _raw(s: CellStats) -> dict[str, Any]:
    return {
        "n": s.n, "successes": s.successes, "success_rate": s.success_rate,
        "success_lo": s.success_lo, "success_hi": s.success_hi,
        "collision_rate": s.collision_rate, "path_length_mm": s.path_length_mm,
        "plan_length_mm": s.plan_length_mm, "length_ratio": s.length_ratio,
        "length_ratio_median": s.length_ratio_median, "time_ratio": s.time_ratio,
        "energy_used": s.energy_used, "energy_ratio": s.energy_ratio,
        "planning_time_median_s": s.planning_time_median_s,
        "planning_time_p95_s": s.planning_time_p95_s, "nodes": s.nodes,
        "waypoints": s.waypoints, "pfr": s.pfr, "cr": s.cr,
        "min_clearance_mm": s.min_clearance_mm,
        **{f"reason_{k}": v for k, v in sorted(s.reasons.items())},
    }


# ------------------------------------------------------------------ tables

KIND_TABLES = {"rect": "Table 3", "sphere": "Table 4", "mixed": "Table 5"}
KIND_HEADER = [
    "Level", "Planner", "Success % [95% CI]", "Paper success %", "Executed length mm",
    "Geometric length mm", "L/L*", "Paper length mm", "Plan time median ms", "p95 ms",
    "Paper time ms", "Nodes", "Waypoints", "Energy used %", "E/E_min", "T/T_min", "PFR %",
    "CR %", "Collisions %",
]


def kinds_tables(res: Results, size: float = 100.0) -> list[Table]:
    """Tables 3-5: one per obstacle kind, rows level x planner."""
    tables = []
    for kind in KINDS:
        name = KIND_TABLES[kind]
        t = Table(f"table{name[-1]}_{kind}", f"{name}: {kind} obstacles, {size:g} mm",
                  list(KIND_HEADER))
        for level in LEVELS:
            key = f"{kind}/{level}/{size:g}"
            for p in res.planners:
                t.rows.append(_kind_row(res, name, key, level, p))
                s = res.cell(key, p)
                t.raw.append({"level": level, "planner": p, **(_raw(s) if s else {})})
        if any(r[2] not in ("missing", "no rows") for r in t.rows):
            t.notes.append(_definitions_note())
            tables.append(t)
    return tables


def _kind_row(res: Results, table: str, key: str, level: str, p: str) -> list[str]:
    s = res.cell(key, p)
    if s is None:
        why = "missing" if p in res.missing else "no rows"
        return [level, label(p), why] + [NA] * (len(KIND_HEADER) - 3)
    return [
        level, label(p), success_text(s), paper(table, key, p, "success"),
        num(s.path_length_mm), num(s.plan_length_mm), num(s.length_ratio, 3),
        paper(table, key, p, "length"), ms(s.planning_time_median_s),
        ms(s.planning_time_p95_s), paper(table, key, p, "time"), num(s.nodes, 0),
        num(s.waypoints, 1), pct(s.energy_used), num(s.energy_ratio, 2), num(s.time_ratio, 2),
        pct(s.pfr), pct(s.cr), pct(s.collision_rate),
    ]


def scales_tables(res: Results, kind: str = "mixed", level: str = "difficult") -> list[Table]:
    """Table 6: difficult mixed scenes at 50, 100 and 200 mm; IDQN-vs-DQN reduction rates."""
    sizes = sorted({r["size"] for r in res.rows if r["kind"] == kind and r["difficulty"] == level})
    if len(sizes) < 2:
        return []
    main = Table("table6_scales", f"Table 6: {level} {kind} scenes by workspace size", [
        "Size mm", "Planner", "Success % [95% CI]", "Paper success %", "Plan time median ms",
        "Paper time ms", "Waypoints", "Paper waypoints",
    ])
    rates = Table("table6_rates", "Table 6 (cont.): IDQN against DQN", [
        "Size mm", "Time reduction %", "Paper time reduction %", "Node reduction %",
        "Paper node reduction %",
    ])
    for size in sizes:
        key = f"{kind}/{level}/{size:g}"
        for p in res.planners:
            s = res.cell(key, p)
            if s is None:
                main.rows.append([f"{size:g}", label(p), "missing"] + [NA] * 5)
                continue
            main.rows.append([
                f"{size:g}", label(p), success_text(s), paper("Table 6", key, p, "success"),
                ms(s.planning_time_median_s), paper("Table 6", key, p, "time"),
                num(s.waypoints, 1), paper("Table 6", key, p, "waypoints"),
            ])
            main.raw.append({"size_mm": size, "planner": p, **_raw(s)})
        d, i = res.cell(key, "dqn"), res.cell(key, "idqn")
        t_red = metrics.reduction_rate(i.planning_time_median_s, d.planning_time_median_s) \
            if d and i else math.nan
        n_red = metrics.reduction_rate(i.waypoints, d.waypoints) if d and i else math.nan
        rates.rows.append([f"{size:g}", pct(t_red), paper("Table 6", key, "idqn", "t_red"),
                           pct(n_red), paper("Table 6", key, "idqn", "n_red")])
        rates.raw.append({"size_mm": size, "time_reduction": t_red, "node_reduction": n_red})
    rates.notes.append(
        "Reduction rate = (DQN - IDQN) / DQN, of the median planning time and of the mean "
        "waypoint count of successful paths (the paper's path *nodes*)."
    )
    return [main, rates]


def hard_tables(res: Results) -> list[Table]:
    """Issue 6: success and executed length over the best known path, family x planner."""
    present = {r["cell"] for r in res.rows}
    cells = [c for c in res.manifest.get("cells", []) if c in present]
    header = ["Family"] + [label(p) for p in res.planners]
    succ = Table("hard_success", "Hard families: success % [95% CI]", list(header))
    ratio = Table("hard_length_ratio",
                  "Hard families: executed length / best known path (median, successes)",
                  list(header))
    for key in cells:
        family = key.split("/")[0]
        srow, rrow = [family], [family]
        for p in res.planners:
            s = res.cell(key, p)
            srow.append(success_text(s) if s else "missing")
            rrow.append(num(s.length_ratio_median, 3) if s else "missing")
            if s:
                succ.raw.append({"family": family, "planner": p, **_raw(s)})
        succ.rows.append(srow)
        ratio.rows.append(rrow)
    ratio.notes.append(
        "Best known path L*: the shortest successful geometric plan or flown trajectory of any "
        "planner on that scene, so the best planner on a scene scores about 1."
    )
    return [succ, ratio]


def ablation_tables(res: Results) -> list[Table]:
    """Table 1: TAR, PFR and CR per variant, mean and spread over training seeds."""
    t = Table("table1_ablation", "Table 1: ablation (mean ± sd over training seeds)", [
        "Variant", "Seeds", "TAR %", "Paper TAR %", "PFR %", "Paper PFR %", "CR %",
        "Paper CR %", "Collisions %",
    ])
    by_variant: dict[str, set[str]] = defaultdict(set)
    for r in res.rows:
        if r.get("variant"):
            by_variant[r["variant"]].add(r["planner"])
    labels = dict(res.manifest.get("variant_labels", {}))
    notes = dict(res.manifest.get("variant_notes", {}))
    order = list(res.manifest.get("variants", [])) or sorted(by_variant)
    for v in order:
        name = labels.get(v, v)
        if v not in by_variant:
            why = notes.get(v) or next(
                (m for k, m in res.missing.items() if k.startswith(f"{v}/")), "no rows")
            t.rows.append([name, "0", why] + [NA] * 6)
            continue
        per_seed = [s for (c, p), s in res.stats.items() if p in by_variant[v]]
        values = {m: metrics.mean_spread([getattr(s, a) for s in per_seed])
                  for m, a in (("tar", "success_rate"), ("pfr", "pfr"), ("cr", "cr"),
                               ("col", "collision_rate"))}
        text = {m: f"{pct(mu)} ± {pct(sd)}" for m, (mu, sd) in values.items()}
        t.rows.append([name, str(len(per_seed)), text["tar"], paper("Table 1", v, "idqn", "tar"),
                       text["pfr"], paper("Table 1", v, "idqn", "pfr"), text["cr"],
                       paper("Table 1", v, "idqn", "cr"), text["col"]])
        t.raw.append({"variant": v, "seeds": len(per_seed),
                      **{f"{m}_{w}": values[m][j] for m in values
                         for j, w in enumerate(("mean", "sd"))}})
    t.notes.append(_definitions_note())
    return [t]


def cells_table(res: Results) -> Table:
    """Every cell x planner with every metric (the long form behind the other tables)."""
    t = Table("all_cells", "All cells", [
        "Cell", "Planner", "Success % [95% CI]", "Executed length mm", "L/L*",
        "Plan time median ms", "p95 ms", "Nodes", "Waypoints", "Energy used %", "E/E_min",
        "T/T_min", "PFR %", "CR %", "Outcomes",
    ])
    cells = {c: i for i, c in enumerate(res.manifest.get("cells", []))}
    planners = {p: i for i, p in enumerate(res.planners)}

    def order(item: tuple[tuple[str, str], CellStats]) -> tuple[int, int, str, str]:
        (c, p), _ = item
        return cells.get(c, len(cells)), planners.get(p, len(planners)), c, p

    for (key, p), s in sorted(res.stats.items(), key=order):
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(s.reasons.items()))
        t.rows.append([
            key, label(p), success_text(s), num(s.path_length_mm), num(s.length_ratio, 3),
            ms(s.planning_time_median_s), ms(s.planning_time_p95_s), num(s.nodes, 0),
            num(s.waypoints, 1), pct(s.energy_used), num(s.energy_ratio, 2),
            num(s.time_ratio, 2), pct(s.pfr), pct(s.cr), outcomes,
        ])
        t.raw.append({"cell": key, "planner": p, **_raw(s)})
    return t


def _definitions_note() -> str:
    return (
        "Success is the executed trajectory reaching the goal (TAR), with a Wilson 95% "
        "interval. Lengths, waypoints, energy and ratios are over successful episodes; "
        "planning time and nodes over all. L* is the best path known for the scene; "
        "T_min = L*/v_max; E_min is the least energy covering L* in the time taken. PFR: "
        "share of proposed actions within the drive limit; CR: share of steps within d_safe "
        "of an obstacle or wall."
    )


TABLES = {
    "kinds": kinds_tables,
    "scales": scales_tables,
    "hard": hard_tables,
    "ablation": ablation_tables,
}


def build_tables(res: Results) -> list[Table]:
    """The suite's tables, then the long table of all cells."""
    tables: list[Table] = []
    for name in res.manifest.get("tables", []):
        if name in TABLES:
            tables += TABLES[name](res)
    return [*tables, cells_table(res)]
