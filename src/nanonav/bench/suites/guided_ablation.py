"""The ``guided-ablation`` suite (issue 13): the guided recipe with the cost to go in the
observation only, in the reward only, in both and in neither, 3 training seeds each; and its
table: success (and collisions) per variant and cell, mean ± sd over the training seeds."""

from __future__ import annotations

from collections import defaultdict

from nanonav.bench import metrics
from nanonav.bench.grid import Ablation, AblationVariant, Cell, PlannerEntry, Suite
from nanonav.bench.results import Results
from nanonav.bench.suites.robust import ROBUST_CONDITIONS
from nanonav.bench.tables import NA, Table, pct, renders

#: What the guided ablation changes in the ``guided`` preset (issue 13): where the cost to go
#: reaches the learner. The paper names the two options (its reward or its state).
_EUCLIDEAN = {"gamma": 1.0, "clearance_penalty": 1.0, "progress": 1.0, "geodesic": 0.0}
GUIDANCE_PARTS = (
    ("obs_only", "guidance in the observation only", (("env.reward_overrides", _EUCLIDEAN),)),
    ("reward_only", "guidance in the reward only", (("env.obs_config.guidance", False),)),
    ("neither", "no guidance (Euclidean progress)", (("env.reward_overrides", _EUCLIDEAN),
                                                     ("env.obs_config.guidance", False))),
)


def guided_ablation_suite() -> Suite:
    """Issue 13: the guided recipe with the cost to go in the observation only, in the reward
    only, in both and in neither, 3 training seeds each, on the scenes where it should matter
    (mazes, traps) and two uncertain conditions. The DQN network (``gdqn``), which trains faster
    than IDQN's, so the study fits its budget."""
    variants = [AblationVariant("full", "guidance in both (gdqn)", "full")]
    variants += [AblationVariant(k, lab, "guidance", overrides=o) for k, lab, o in GUIDANCE_PARTS]
    conditions = dict(ROBUST_CONDITIONS)
    return Suite(
        name="guided-ablation",
        description="issue 13: where the cost to go reaches the learner, 3 seeds each",
        planners=(PlannerEntry("gdqn"),),
        cells=(Cell("maze", "difficult", 100.0), Cell("trap", "difficult", 100.0),
               Cell("mixed", "difficult", 100.0, conditions=conditions["3 gates"],
                    label="3 gates"),
               Cell("mixed", "difficult", 100.0, conditions=conditions["Taylor-Green 0.8"],
                    label="Taylor-Green 0.8")),
        episodes=50,
        tables=("guided_ablation",),
        chunk=25,
        ablation=Ablation(algo="dqn", preset="guided", variants=tuple(variants),
                          train_steps=400_000),
    )


# ------------------------------------------------------------------ tables


@renders("guided_ablation")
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
