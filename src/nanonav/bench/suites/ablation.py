"""The ``ablation`` suite: Table 1 of the NP-IDQN paper, IDQN retrained without one observation
group or one of its own parts at a time, 3 training seeds each (the training is
:mod:`nanonav.bench.ablation`'s); and its table: TAR, PFR and CR per variant, mean and spread
over the training seeds, beside the change the paper reports."""

from __future__ import annotations

import math
from collections import defaultdict

from nanonav.bench import metrics
from nanonav.bench import paper as published_figures
from nanonav.bench.grid import Ablation, AblationVariant, Cell, PlannerEntry, Suite
from nanonav.bench.results import Results
from nanonav.bench.tables import (
    NA,
    Table,
    definitions_note,
    delta,
    finite,
    num,
    pct,
    renders,
)

#: The paper's Table 1 observation groups, in its order.
OBSERVATION_GROUPS = (
    "position",
    "velocity",
    "resistance",
    "obstacle distance",
    "step length",
    "energy",
)

#: IDQN's own parts, each as the training-config setting (``section.field``) that removes it.
IDQN_PARTS = (
    ("no_attention", "w/o attention", (("network.attention", False),)),
    ("no_residual", "w/o residual block", (("network.residual", False),)),
    ("no_layernorm", "w/o LayerNorm", (("network.layer_norm", False),)),
    ("no_output_layernorm", "w/o output LayerNorm", (("network.output_norm", False),)),
    # The full model has no output LayerNorm (eq. (17) is optional), so its removal is the
    # full model; the variant that adds it measures the choice instead.
    ("with_output_layernorm", "with output LayerNorm", (("network.output_norm", True),)),
    ("no_per", "w/o prioritized replay", (("dqn.prioritized", False),)),
    ("no_curriculum", "w/o curriculum", (("curriculum.enabled", False),)),
)


def ablation_suite() -> Suite:
    """Table 1 of the paper plus IDQN's parts removed one at a time."""
    variants = [AblationVariant("full", "IDQN (full)", "full")]
    variants += [
        AblationVariant(f"no_{g.replace(' ', '_')}", f"w/o {g}", "observation", drop_obs=(g,))
        for g in OBSERVATION_GROUPS
    ]
    variants += [AblationVariant(k, lab, "idqn", overrides=o) for k, lab, o in IDQN_PARTS]
    return Suite(
        name="ablation",
        description="NP-IDQN paper, Table 1: retrained without one part at a time, 3 seeds",
        planners=(PlannerEntry("idqn"),),
        cells=(Cell("mixed", "difficult", 100.0),),
        episodes=50,
        tables=("ablation",),
        chunk=25,
        ablation=Ablation(variants=tuple(variants)),
    )


# ------------------------------------------------------------------ tables


ABLATION_METRICS = (("tar", "success_rate"), ("pfr", "pfr"), ("cr", "cr"),
                    ("col", "collision_rate"))


@renders("ablation")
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
        rel = 100 * (ours - base) / base if finite(base) and base else math.nan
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
    t.notes.append(definitions_note())
    return [t]
