"""The ``swarm`` suite (issue 14): the swarm navigators on swarms of 2 to 128 robots, and its
tables: one line per swarm cell and navigator, and the issue's targets judged on them. The
rows are :mod:`nanonav.bench.swarm`'s (one per swarm scene)."""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

from nanonav.bench.grid import Cell, PlannerEntry, Suite
from nanonav.bench.results import Results
from nanonav.bench.swarm import aggregate_swarm
from nanonav.bench.tables import NA, Table, finite, label, num, pct, renders
from nanonav.world.conditions.menu import pick

#: The swarm suite's swarm sizes, flows (``(label, ConditionsSpec fields)``, its subset of the
#: named conditions) and the scenes of
#: its 128-robot cells (fewer than the rest: they are by far the costliest to fly).
SWARM_ROBOTS = (2, 8, 32, 128)
SWARM_FLOWS: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = tuple(
    (c.label, c.fields) for c in pick(("calm", "ABC 0.3")))
SWARM_LARGE_EPISODES = 20


def swarm_suite() -> Suite:
    """Issue 14: ``independent``, ``prioritized``, ``orca`` and the learned decentralised
    ``sgidqn`` (registered, and its bare network), with ``gidqn`` (no robot tokens; its
    anticipating shield still keeps clear of the robots it senses) on swarms of 2, 8, 32 and
    128 robots on simple and difficult sphere 100 mm scenes, calm and in ABC flow at 0.3
    v_max, with random endpoints, and calm in the ``swap`` layout (pairs exchange places, so
    every pair must cross). One row per swarm scene (:mod:`nanonav.bench.swarm`)."""
    cells = []
    for k in SWARM_ROBOTS:
        for level in ("simple", "difficult"):
            for layout, flows in (("random", SWARM_FLOWS), ("swap", SWARM_FLOWS[:1])):
                for flow, cond in flows:
                    cells.append(Cell(
                        "sphere", level, 100.0,
                        conditions=(("robots", k), ("robot_layout", layout), *cond),
                        label=f"K={k} {layout}, {level}, {flow}",
                        episodes=SWARM_LARGE_EPISODES if k >= 128 else None))
    return Suite(
        name="swarm",
        description="Swarms of 2 to 128 robots: all reached, robot-robot collisions, makespan, "
                    "flown length over the single-robot A* lengths, compute per decision",
        planners=(PlannerEntry("independent"), PlannerEntry("prioritized"),
                  PlannerEntry("orca"), PlannerEntry("sgidqn"),
                  PlannerEntry("sgidqn", kwargs=(("shield", False), ("tolerance", 0.0)),
                               alias="sgidqn-bare"),
                  PlannerEntry("gidqn")),
        cells=tuple(cells),
        episodes=100,
        tables=("swarm",),
        figure_episodes=0,  # a swarm row keeps no trajectories (benchmarks/swarm_figures.py)
        chunk=10,
        training_logs=(("sgidqn", "sgidqn.train.jsonl"),),
    )


# ------------------------------------------------------------------ tables


@renders("swarm")
def swarm_tables(res: Results) -> list[Table]:
    """Issue 14: one line per swarm cell and navigator (one row per swarm scene behind it),
    then the issue's targets judged on them."""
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
    ratio = max((a["length_ratio"] for _, a in mine if finite(a["length_ratio"])), default=math.nan)
    t.rows.append(["sum-of-lengths ratio <= 1.10 at K = 32",
                   f"{label(best)}: at most {num(ratio, 3)} (cell means)" if best else NA,
                   verdict(ratio <= 1.10 if finite(ratio) else None)])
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
