"""The NP-IDQN paper's published figures, read from the package data ``bench/paper_data``.

Tables 3-6 (success %, mean path length mm, planning time s per path, Table 6's node count)
and the Table 1 ablation (the change in one metric when one state group is removed) are
shipped as CSV with their source named in ``paper_data/README.md``; nothing here reads
outside the package. :func:`published` answers one figure, :func:`ablation_change` one
Table 1 entry. The report quotes :data:`STATEMENT` beside every table that holds them.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import cache
from importlib.resources import files

from nanonav.bench.metrics import reduction_rate

#: Our planner names -> the paper's planner whose figures they stand beside. The learned
#: planners in every flavour (registered with shield and tie-break, bare ``-argmax``, and the
#: faithful ``-paper`` runs) are the paper's DQN / IDQN method.
PAPER_PLANNER = {
    "astar": "astar", "rrtstar": "rrtstar",
    "dqn": "dqn", "dqn-argmax": "dqn", "dqn-paper": "dqn",
    "idqn": "idqn", "idqn-argmax": "idqn", "idqn-paper": "idqn",
}
#: Ablation variant keys -> the paper's Table 1 group names.
ABLATION_GROUP = {
    "no_position": "position", "no_velocity": "velocity", "no_resistance": "resistance",
    "no_obstacle_distance": "obstacle_distance", "no_step_length": "step",
    "no_energy": "energy",
}
#: Which planners the paper measured as geometric plans (the rest: flown rollouts).
GEOMETRIC = ("astar", "rrtstar")

STATEMENT = (
    "The *paper* columns are the NP-IDQN paper's published figures (Tables 1 and 3-6, shipped "
    "as `nanonav/bench/paper_data/*.csv`, source in its README), quoted, never tuned to. They "
    "are single numbers: the paper gives no sample sizes and no intervals. Its A* and RRT* "
    "lengths and times are those of geometric plans, its DQN and IDQN figures of flown "
    "rollouts; its times are seconds per path on its own hardware (one RTX A5000 GPU, "
    "PyTorch 1.12, a NumPy simulator). Ours are measured on the scenes and seeds listed "
    "above, with Wilson 95% intervals on success; lengths are means over successful "
    "episodes; times are per path on this machine's CPUs (medians). The *Δ* columns are ours "
    "minus the paper's (success in percentage points); the length difference compares like "
    "with like, our geometric plan for A* and RRT* and our flown path for the learned "
    "planners. Every DQN/IDQN flavour of ours (the registered planners, `-argmax`, and the "
    "faithful `-paper` models) is set beside the paper's DQN/IDQN."
)


@dataclass(frozen=True)
class Published:
    """One row of Tables 3-6 (NaN where the paper prints nothing)."""

    table: str
    success_pct: float
    path_mm: float
    time_s: float
    nodes: float


def _float(text: str) -> float:
    return float(text) if text.strip() else math.nan


def _data(name: str) -> list[dict[str, str]]:
    text = files("nanonav.bench").joinpath("paper_data", name).read_text(encoding="utf-8")
    return list(csv.DictReader(text.splitlines()))


@cache
def _tables() -> dict[tuple[str, str, str, float, str], Published]:
    """Keyed by table too: the mixed difficult 100 mm cell is in Tables 5 and 6, and the paper
    prints IDQN's time there as 4.7 s in one and 4.6 s in the other."""
    out = {}
    for r in _data("tables.csv"):
        table = f"Table {r['table']}"
        key = (table, r["kind"], r["difficulty"], float(r["size_mm"]), r["planner"])
        out[key] = Published(table, _float(r["success_pct"]), _float(r["path_mm"]),
                             _float(r["time_s"]), _float(r["nodes"]))
    return out


@cache
def _ablation() -> dict[str, tuple[str, float]]:
    return {r["removed_group"]: (r["metric"], float(r["change_pct"]))
            for r in _data("ablation.csv")}


def published(table: str, kind: str, difficulty: str, size_mm: float,
              planner: str) -> Published | None:
    """The paper's figures in ``table`` (``"Table 3"`` .. ``"Table 6"``) for our ``planner``
    on (kind, difficulty, size), or None."""
    name = PAPER_PLANNER.get(planner)
    if name is None:
        return None
    return _tables().get((table, kind, difficulty, float(size_mm), name))


def ablation_change(variant: str) -> tuple[str, float] | None:
    """Table 1: ``(metric, change %)`` the paper reports when ``variant``'s group is removed
    (metric one of ``TAR``, ``PFR``, ``CR``), or None where it reports nothing."""
    group = ABLATION_GROUP.get(variant)
    return None if group is None else _ablation().get(group)


def reduction_rates(difficulty: str, kind: str, size_mm: float) -> tuple[float, float]:
    """Table 6's IDQN-vs-DQN reduction rates (time, nodes), ``(DQN - IDQN) / DQN``, from the
    paper's own figures (NaN where missing)."""
    d = published("Table 6", kind, difficulty, size_mm, "dqn")
    i = published("Table 6", kind, difficulty, size_mm, "idqn")
    if d is None or i is None:
        return math.nan, math.nan
    return reduction_rate(i.time_s, d.time_s), reduction_rate(i.nodes, d.nodes)
