"""Tables laid out like the NP-IDQN paper's, rendered from aggregated results.

Tables 3-5 (one per obstacle kind: rows level x planner), Table 6 (difficult mixed scenes per
workspace size, with the IDQN-vs-DQN time- and node-reduction rates), Table 1 (the ablation:
TAR, PFR, CR as mean ± sd over training seeds), the ``hard`` matrices (success and executed
length over the best known path, family x planner) and one long table of every cell. Each
table renders as Markdown (formatted, with a *paper* column beside ours where the paper has
a figure) and as CSV (raw numbers).

Published figures come from :mod:`nanonav.bench.paper` (the package data
``bench/paper_data``): every *paper* column beside ours, with a *Δ* column (ours minus the
paper's); :data:`~nanonav.bench.paper.STATEMENT` says what the two kinds of number are.
"""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

from nanonav.bench import metrics
from nanonav.bench import paper as published_figures
from nanonav.bench.metrics import CellStats
from nanonav.bench.results import Results
from nanonav.bench.suites import KINDS, LEVELS, PLANNER_LABELS

NA = "n/a"
#: What a table shows for a navigator that refused every episode of a cell.
REFUSED = "refused"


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
        lines.append("")
        for n in self.notes:  # one paragraph each
            lines += [n, ""]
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
    """Success % with its interval, or ``refused`` for a navigator that flew nothing (a 0%
    with an interval and a paper delta would read as a result)."""
    if s.all_refused:
        return REFUSED
    return f"{pct(s.success_rate)} [{pct(s.success_lo)}, {pct(s.success_hi)}]"


def _ok(x: Any) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


def fig(x: float, digits: int = 1) -> str:
    """A published figure (as printed, up to ``digits`` decimals) or n/a."""
    if not _ok(x):
        return NA
    text = f"{x:.{digits}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def delta(ours: float, theirs: float, digits: int = 1) -> str:
    """``ours - theirs`` with its sign, or n/a when either is missing."""
    return NA if not (_ok(ours) and _ok(theirs)) else f"{ours - theirs:+.{digits}f}"


def comparable_length(s: CellStats, planner: str) -> float:
    """Our length to set beside the paper's: the geometric plan for the planners the paper
    measured as plans (A*, RRT*), the flown path for the rest."""
    name = published_figures.PAPER_PLANNER.get(planner, planner)
    return s.plan_length_mm if name in published_figures.GEOMETRIC else s.path_length_mm


def _comparison(s: CellStats, pub: published_figures.Published | None,
                planner: str) -> dict[str, float]:
    """Paper figures beside ours and the differences (success in pp, length mm, time ms)."""
    nan = math.nan
    p_succ, p_len, p_time = (pub.success_pct, pub.path_mm, pub.time_s) if pub else (nan,) * 3
    p_nodes = pub.nodes if pub else nan
    ours_len = comparable_length(s, planner)
    return {
        "paper_success_pct": p_succ, "delta_success_pp": 100 * s.success_rate - p_succ,
        "paper_path_mm": p_len, "delta_path_mm": ours_len - p_len,
        "paper_time_ms": 1000 * p_time,
        "delta_time_ms": 1000 * (s.planning_time_median_s - p_time),
        "paper_nodes": p_nodes, "delta_nodes": s.waypoints - p_nodes,
    }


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
        "min_clearance_mm": s.min_clearance_mm, "refused": s.refused,
        **{f"reason_{k}": v for k, v in sorted(s.reasons.items())},
    }


# ------------------------------------------------------------------ tables

KIND_TABLES = {"rect": "Table 3", "sphere": "Table 4", "mixed": "Table 5"}
KIND_HEADER = [
    "Level", "Planner", "Success % [95% CI]", "Paper success %", "Δ success pp",
    "Executed length mm", "Geometric length mm", "L/L*", "Paper length mm", "Δ length mm",
    "Plan time median ms", "p95 ms", "Paper time ms", "Δ time ms", "Nodes", "Waypoints",
    "Energy used %", "E/E_min", "T/T_min", "PFR %", "CR %", "Collisions %",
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
                s = res.cell(key, p)
                pub = published_figures.published(name, kind, level, size, p)
                t.rows.append(_kind_row(res, s, pub, level, p))
                cmp = _comparison(s, pub, p) if s and not s.all_refused else {}
                t.raw.append({"level": level, "planner": p, **(_raw(s) if s else {}), **cmp})
        if any(r[2] not in ("missing", "no rows") for r in t.rows):
            t.notes.append(_definitions_note())
            tables.append(t)
    return tables


def _kind_row(res: Results, s: CellStats | None, pub: published_figures.Published | None,
              level: str, p: str) -> list[str]:
    if s is None or s.all_refused:
        why = REFUSED if s else "missing" if p in res.missing else "no rows"
        return [level, label(p), why] + [NA] * (len(KIND_HEADER) - 3)
    c = _comparison(s, pub, p)
    return [
        level, label(p), success_text(s), fig(c["paper_success_pct"]),
        delta(100 * s.success_rate, c["paper_success_pct"]),
        num(s.path_length_mm), num(s.plan_length_mm), num(s.length_ratio, 3),
        fig(c["paper_path_mm"]), delta(comparable_length(s, p), c["paper_path_mm"]),
        ms(s.planning_time_median_s), ms(s.planning_time_p95_s), fig(c["paper_time_ms"], 0),
        delta(1000 * s.planning_time_median_s, c["paper_time_ms"], 0), num(s.nodes, 0),
        num(s.waypoints, 1), pct(s.energy_used), num(s.energy_ratio, 2), num(s.time_ratio, 2),
        pct(s.pfr), pct(s.cr), pct(s.collision_rate),
    ]


#: The (DQN, IDQN) pairs whose reduction rates Table 6 shows: ours, and the faithful run's.
RATE_PAIRS = (("dqn", "idqn"), ("dqn-paper", "idqn-paper"))


def scales_tables(res: Results, kind: str = "mixed", level: str = "difficult") -> list[Table]:
    """Table 6: difficult mixed scenes at 50, 100 and 200 mm; IDQN-vs-DQN reduction rates."""
    sizes = sorted({r["size"] for r in res.rows if r["kind"] == kind and r["difficulty"] == level})
    if len(sizes) < 2:
        return []
    main = Table("table6_scales", f"Table 6: {level} {kind} scenes by workspace size", [
        "Size mm", "Planner", "Success % [95% CI]", "Paper success %", "Δ success pp",
        "Plan time median ms", "Paper time ms", "Δ time ms", "Waypoints", "Paper nodes",
        "Δ nodes",
    ])
    rates = Table("table6_rates", "Table 6 (cont.): IDQN against DQN", [
        "Size mm", "Pair", "Time reduction %", "Paper time reduction %", "Δ time pp",
        "Node reduction %", "Paper node reduction %", "Δ nodes pp",
    ])
    pairs = [RATE_PAIRS[0]] + [pr for pr in RATE_PAIRS[1:] if set(pr) & set(res.planners)]
    for size in sizes:
        key = f"{kind}/{level}/{size:g}"
        for p in res.planners:
            s = res.cell(key, p)
            if s is None or s.all_refused:
                main.rows.append([f"{size:g}", label(p), REFUSED if s else "missing"]
                                 + [NA] * 8)
                continue
            c = _comparison(s, published_figures.published("Table 6", kind, level, size, p), p)
            main.rows.append([
                f"{size:g}", label(p), success_text(s), fig(c["paper_success_pct"]),
                delta(100 * s.success_rate, c["paper_success_pct"]),
                ms(s.planning_time_median_s), fig(c["paper_time_ms"], 0),
                delta(1000 * s.planning_time_median_s, c["paper_time_ms"], 0),
                num(s.waypoints, 1), fig(c["paper_nodes"], 0),
                delta(s.waypoints, c["paper_nodes"]),
            ])
            main.raw.append({"size_mm": size, "planner": p, **_raw(s), **c})
        p_t, p_n = published_figures.reduction_rates(level, kind, size)
        for dq, iq in pairs:
            d, i = res.cell(key, dq), res.cell(key, iq)
            if (d and d.all_refused) or (i and i.all_refused):
                d = i = None  # a refusal planned nothing: no rate
            t_red = metrics.reduction_rate(i.planning_time_median_s, d.planning_time_median_s) \
                if d and i else math.nan
            n_red = metrics.reduction_rate(i.waypoints, d.waypoints) if d and i else math.nan
            rates.rows.append([f"{size:g}", f"{label(iq)} vs {label(dq)}", pct(t_red), pct(p_t),
                               delta(100 * t_red, 100 * p_t), pct(n_red), pct(p_n),
                               delta(100 * n_red, 100 * p_n)])
            rates.raw.append({"size_mm": size, "dqn": dq, "idqn": iq, "time_reduction": t_red,
                              "node_reduction": n_red, "paper_time_reduction": p_t,
                              "paper_node_reduction": p_n})
    rates.notes.append(
        "Reduction rate = (DQN - IDQN) / DQN, of the median planning time and of the mean "
        "waypoint count of successful paths (the paper's path *nodes*); the paper's rates are "
        "computed from its Table 6 figures (mean times, node counts)."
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


def _refused(res: Results, cell: str, planner: str) -> bool:
    """Whether ``planner`` refused every scene of ``cell`` (a knowledge level it cannot use)."""
    return all("refused" in (r.get("info") or {}) for r in res.rows
               if r["cell"] == cell and r["planner"] == planner)


def robust_tables(res: Results) -> list[Table]:
    """Issue 11: success by condition (navigator columns), and why the failures failed."""
    present = {r["cell"] for r in res.rows}
    cells = [c for c in res.manifest.get("cells", []) if c in present]
    labels = res.manifest.get("cell_labels", {})
    header = ["Condition", "Knowledge"] + [label(p) for p in res.planners]
    succ = Table("robust_success", "Success % [95% CI] by condition", list(header))
    fail = Table("robust_failures", "Failures by condition (collision / timeout / energy / "
                 "no_path, of the episodes)", list(header))
    length = Table("robust_length", "Executed length / best known path (median, successes)",
                   list(header))
    levels = {r["cell"]: r.get("knowledge", "map") for r in res.rows}
    for key in cells:
        name = labels.get(key, key)
        row_s, row_f, row_l = [name, levels[key]], [name, levels[key]], [name, levels[key]]
        for p in res.planners:
            st = res.cell(key, p)
            if st is None:
                row_s.append("missing")
                row_f.append("missing")
                row_l.append("missing")
                continue
            if st.reasons.get("no_path", 0) == st.n and _refused(res, key, p):
                row_s.append("refuses")  # it cannot fly at this knowledge level
                row_f.append("refuses")
                row_l.append("refuses")
                continue
            row_s.append(success_text(st))
            row_f.append(" / ".join(str(st.reasons.get(k, 0))
                                    for k in ("collision", "timeout", "energy", "no_path")))
            row_l.append(num(st.length_ratio_median, 3))
            succ.raw.append({"condition": name, "knowledge": levels[key], "planner": p,
                             **_raw(st)})
        succ.rows.append(row_s)
        fail.rows.append(row_f)
        length.rows.append(row_l)
    succ.notes.append(
        "Flow strengths are in units of v_max (uniform and Poiseuille flow across the "
        "start-goal line; ABC and Taylor-Green at their RMS speed); the disturbance is quoted "
        "as the Peclet number Pe = v_max * 1 mm / D. At map knowledge navigators know the "
        "obstacles only: flow and movers are felt, not known. A navigator that cannot fly at a "
        "level refuses (no_path).")
    return [succ, fail, length]


def swarm_tables(res: Results) -> list[Table]:
    """Issue 14: one line per swarm cell and navigator (one row per swarm scene behind it),
    then the issue's targets judged on them."""
    from nanonav.bench.swarm import aggregate_swarm

    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in res.rows:
        if "robots" in r or r.get("suite") == "swarm":
            groups[(r["cell"], r["planner"])].append(r)
    labels = res.manifest.get("cell_labels", {})
    cells = [c for c in res.manifest.get("cells", []) if any((c, p) in groups
                                                              for p in res.planners)]
    t = Table("swarm", "Swarms: all reached, robot-robot contact, makespan, length, compute", [
        "Cell", "Navigator", "Scenes", "All reached % [95% CI]", "Robots reached %",
        "Robots touched / scene (scenes with any)", "Makespan median s",
        "Length ratio", "ms / decision / robot",
    ])
    stats: dict[tuple[str, str], dict[str, Any]] = {}
    for key in cells:
        for p in res.planners:
            if (key, p) not in groups:
                t.rows.append([labels.get(key, key), label(p), "0"] + ["missing"] * 6)
                continue
            a = stats[(key, p)] = aggregate_swarm(groups[(key, p)])
            t.rows.append([
                labels.get(key, key), label(p), str(a["n"]),
                f"{pct(a['all_reached'])} [{pct(a['lo'])}, {pct(a['hi'])}]",
                pct(a["robot_success"]),
                f"{num(a['collisions_mean'], 2)} ({a['collision_scenes']})",
                num(a["makespan_median_s"], 0), num(a["length_ratio"], 3),
                num(a["ms_per_decision"], 3),
            ])
            t.raw.append({"cell": key, "label": labels.get(key, key), "planner": p, **a})
    t.notes.append(
        "One row per swarm scene: all reached is the share of scenes in which every robot "
        "reached its goal; robots touched counts the robots whose flight ended touching "
        "another robot. Makespan (when the last robot's episode ended) and the length ratio "
        "(the sum of flown lengths over the sum of the robots' single-robot A* plan lengths, "
        "mean) are over the scenes where every robot reached: a crashed robot's short flight "
        "would flatter both (the CSV has the ratio over all scenes too). Compute: the "
        "navigator's planning and decision time over its robots' decisions (one per physics "
        "step), wall-clock on the machine that ran the rows; tracking a geometric plan and "
        "the simulator are not in it.")
    return [t, _swarm_targets(stats, groups, labels)]


def _swarm_targets(stats: dict[tuple[str, str], dict[str, Any]],
                   groups: dict[tuple[str, str], list[dict[str, Any]]],
                   labels: dict[str, str]) -> Table:
    """The issue's swarm targets, each with what was measured and whether it is met."""
    t = Table("swarm_targets", "Swarm targets (issue 14)", ["Target", "Measured", "Met"])
    robots = {key: int(next((r["robots"] for r in rows if "robots" in r), 0))
              for key, rows in groups.items()}  # error rows carry no swarm figures

    def verdict(ok: bool | None) -> str:
        return "no data" if ok is None else ("yes" if ok else "no")

    coordinated = [p for p in ("prioritized", "orca") if any(p == q for _, q in stats)]
    parts, ok = [], None
    for p in coordinated:
        mine = [a for (c, q), a in stats.items() if q == p]
        touched = sum(a["collisions_total"] for a in mine)
        scenes = sum(a["collision_scenes"] for a in mine)
        parts.append(f"{label(p)}: {touched} robots touched in {scenes} of "
                     f"{sum(a['n'] for a in mine)} scenes")
        ok = (ok is not False) and touched == 0
    t.rows.append(["zero robot-robot collisions for prioritized and orca at every K",
                   "; ".join(parts) or NA, verdict(ok)])
    at32 = {(c, p): a for (c, p), a in stats.items() if robots[(c, p)] == 32}
    best = max({p for _, p in at32}, default=None, key=lambda p: (
        sum(a["all_reached"] * a["n"] for (c, q), a in at32.items() if q == p), p))
    mine = [(c, a) for (c, p), a in at32.items() if p == best]
    worst = min(mine, key=lambda ca: ca[1]["all_reached"], default=None)
    t.rows.append([
        "all reached >= 95% at K = 32 for the best navigator",
        f"{label(best)}: {pct(worst[1]['all_reached'])}% in its worst K = 32 cell "
        f"({labels.get(worst[0], worst[0])}), {pct(_pooled(mine, 'all_reached'))}% over all"
        if worst else NA,
        verdict(worst[1]["all_reached"] >= 0.95 if worst else None)])
    ratio = max((a["length_ratio"] for _, a in mine if _ok(a["length_ratio"])), default=math.nan)
    t.rows.append(["sum-of-lengths ratio <= 1.10 at K = 32",
                   f"{label(best)}: at most {num(ratio, 3)} (cell means)" if best else NA,
                   verdict(ratio <= 1.10 if _ok(ratio) else None)])
    at128 = {(c, p): a for (c, p), a in stats.items() if robots[(c, p)] == 128}
    worst_ms = {p: max(a["ms_per_decision"] for (c, q), a in at128.items() if q == p)
                for _, p in at128}
    t.rows.append(["compute per decision per robot under 1 ms at K = 128",
                   "; ".join(f"{label(p)}: at most {num(v, 3)} ms" for p, v in
                             sorted(worst_ms.items())) or NA,
                   verdict(all(v < 1.0 for v in worst_ms.values()) if worst_ms else None)])
    learned = [a for (c, q), a in stats.items() if q == "sgidqn"]
    if learned:  # the issue sets it no target: what it measured, beside the targets
        mine32 = [(c, a) for (c, q), a in at32.items() if q == "sgidqn"]
        worst32 = min((a["all_reached"] for _, a in mine32), default=math.nan)
        t.rows.append([
            "(no target) the learned decentralised navigator, sgidqn",
            f"{sum(a['collisions_total'] for a in learned)} robots touched in "
            f"{sum(a['collision_scenes'] for a in learned)} of {sum(a['n'] for a in learned)} "
            f"scenes; all reached at K = 32 {pct(_pooled(mine32, 'all_reached'))}% "
            f"(worst cell {pct(worst32)}%)", "-"])
    t.notes.append("Best navigator: the one with the most all-reached scenes over the K = 32 "
                   "cells. Compute is a wall-clock figure of the machine that ran the rows.")
    t.raw = [dict(zip(("target", "measured", "met"), row, strict=True)) for row in t.rows]
    return t


def _pooled(items: list[tuple[str, dict[str, Any]]], key: str) -> float:
    n = sum(a["n"] for _, a in items)
    return sum(a[key] * a["n"] for _, a in items) / n if n else math.nan


ABLATION_METRICS = (("tar", "success_rate"), ("pfr", "pfr"), ("cr", "cr"),
                    ("col", "collision_rate"))


def ablation_tables(res: Results) -> list[Table]:
    """Table 1: TAR, PFR and CR per variant, mean and spread over training seeds, beside the
    change the paper reports when that state group is removed."""
    t = Table("table1_ablation", "Table 1: ablation (mean ± sd over training seeds)", [
        "Variant", "Seeds", "TAR %", "PFR %", "CR %", "Collisions %", "Paper metric",
        "Paper change %", "Our change pp", "Our change rel %", "Δ pp",
    ])
    by_variant: dict[str, set[str]] = defaultdict(set)
    for r in res.rows:
        if r.get("variant"):
            by_variant[r["variant"]].add(r["planner"])
    labels = dict(res.manifest.get("variant_labels", {}))
    notes = dict(res.manifest.get("variant_notes", {}))
    order = list(res.manifest.get("variants", [])) or sorted(by_variant)
    values: dict[str, dict[str, tuple[float, float]]] = {}
    seeds: dict[str, int] = {}
    for v in order:
        if v in by_variant:
            per_seed = [s for (c, p), s in res.stats.items() if p in by_variant[v]]
            seeds[v] = len(per_seed)
            values[v] = {m: metrics.mean_spread([getattr(s, a) for s in per_seed])
                         for m, a in ABLATION_METRICS}
    full = values.get("full", {})
    for v in order:
        name = labels.get(v, v)
        change = published_figures.ablation_change(v)
        p_metric, p_change = change if change else (NA, math.nan)
        if v not in values:
            why = notes.get(v) or next(
                (m for k, m in res.missing.items() if k.startswith(f"{v}/")), "no rows")
            t.rows.append([name, "0", why] + [NA] * 3 + [p_metric, delta(p_change, 0.0)]
                          + [NA] * 3)
            continue
        text = {m: f"{pct(mu)} ± {pct(sd)}" for m, (mu, sd) in values[v].items()}
        key = p_metric.lower()
        ours = values[v][key][0] if change else math.nan
        base = full[key][0] if change and full else math.nan
        pp = 100 * (ours - base)
        rel = 100 * (ours - base) / base if _ok(base) and base else math.nan
        t.rows.append([name, str(seeds[v]), text["tar"], text["pfr"], text["cr"], text["col"],
                       p_metric, delta(p_change, 0.0), num(pp), num(rel), delta(pp, p_change)])
        t.raw.append({"variant": v, "seeds": seeds[v],
                      **{f"{m}_{w}": values[v][m][j] for m in values[v]
                         for j, w in enumerate(("mean", "sd"))},
                      "paper_metric": p_metric if change else None, "paper_change_pct": p_change,
                      "our_change_pp": pp, "our_change_rel_pct": rel})
    t.notes.append(
        "Paper change %: Table 1 of the paper, the change in one metric (TAR, PFR or CR) when "
        "that state group is removed; the paper does not say whether it is in percentage "
        "points or relative to the full model, so ours is given both ways (variant mean minus "
        "the full model's mean), and Δ compares the percentage points. The paper removed "
        "groups from its own 10-value state; ours are removed from our agents' sensor state "
        "(position means the goal-relative position there). Our CR counts steps within "
        "d_safe, the paper's obstacle contacts per motion step."
    )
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


def guided_ablation_tables(res: Results) -> list[Table]:
    """Issue 13: success (and collisions) per variant and cell, mean ± sd over the training
    seeds: where the cost to go reaches the learner."""
    present = {r["cell"] for r in res.rows}
    cells = [c for c in res.manifest.get("cells", []) if c in present]
    cell_labels = res.manifest.get("cell_labels", {})
    names = [cell_labels.get(c, c) for c in cells]
    t = Table("guided_ablation", "Guidance ablation: success % (collisions %), mean ± sd over "
              "training seeds, bare networks", ["Variant", "Seeds", *names])
    by_variant: dict[str, set[str]] = defaultdict(set)
    for r in res.rows:
        if r.get("variant"):
            by_variant[r["variant"]].add(r["planner"])
    labels = dict(res.manifest.get("variant_labels", {}))
    for v in list(res.manifest.get("variants", [])) or sorted(by_variant):
        models = sorted(by_variant.get(v, ()))
        row = [labels.get(v, v), str(len(models))]
        for c in cells:
            per_seed = [res.stats[(c, p)] for p in models if (c, p) in res.stats]
            if not per_seed:
                row.append(NA)
                continue
            sm, ss = metrics.mean_spread([s.success_rate for s in per_seed])
            cm, _ = metrics.mean_spread([s.collision_rate for s in per_seed])
            row.append(f"{pct(sm)} ± {pct(ss)} ({pct(cm)})")
        t.rows.append(row)
    return [t]


TABLES = {
    "guided_ablation": guided_ablation_tables,
    "robust": robust_tables,
    "swarm": swarm_tables,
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
