"""Metrics: Wilson intervals against known values, best-path ratios, aggregation."""

from __future__ import annotations

import math

import pytest

from nanonav.bench import metrics
from nanonav.world.physics import PhysicsParams


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        # Closed forms: k = 0 gives (0, z^2 / (n + z^2)); k = n mirrors it.
        (0, 10, 0.0, 3.841459 / 13.841459),
        (10, 10, 10 / 13.841459, 1.0),
        # Published 95% Wilson intervals (e.g. Newcombe 1998, Table I; Brown, Cai & DasGupta).
        (5, 10, 0.2366, 0.7634),
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (1, 29, 0.0061, 0.1718),
    ],
)
def test_wilson_known_values(k, n, lo, hi):
    got_lo, got_hi = metrics.wilson_interval(k, n)
    assert got_lo == pytest.approx(lo, abs=6e-5)
    assert got_hi == pytest.approx(hi, abs=6e-5)


def test_wilson_edges_and_errors():
    assert metrics.wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = metrics.wilson_interval(50, 100)
    assert lo < 0.5 < hi and hi - 0.5 == pytest.approx(0.5 - lo)
    with pytest.raises(ValueError, match="successes"):
        metrics.wilson_interval(11, 10)


def _row(planner, seed, success, length, plan_length, steps, energy_used, clear=1.0):
    return {
        "cell": "mixed/difficult/100", "scene_seed": seed, "planner": planner, "size": 100.0,
        "success": success, "plan_success": plan_length is not None, "plan_clearance_mm": clear,
        "path_length_mm": length, "plan_length_mm": plan_length, "steps": steps,
        "energy_used": energy_used, "reason": "goal" if success else "collision",
        "feasible_fraction": 1.0, "near_fraction": 0.25, "nodes": 10, "waypoints": 4,
        "min_clearance_mm": 2.5, "timing": {"planning_time_s": 0.01 * steps},
    }


def test_best_lengths_take_the_shortest_known_path_per_scene():
    rows = [
        _row("a", 1, True, 120.0, 110.0, 130, 0.3),
        _row("b", 1, True, 105.0, None, 110, 0.3),
        _row("c", 1, False, 50.0, 40.0, 60, 0.1, clear=-0.5),  # a colliding plan never counts
        _row("a", 2, False, 70.0, 90.0, 80, 0.2),  # a clear plan counts though its flight failed
        _row("a", 3, False, 70.0, None, 80, 0.2),
    ]
    best = metrics.best_lengths(rows)
    assert best == {("mixed/difficult/100", 1): 105.0, ("mixed/difficult/100", 2): 90.0}


def test_bound_ratios_match_the_physics():
    phys = PhysicsParams()
    row = _row("a", 1, True, 120.0, 110.0, 200, 0.5)
    r = metrics.bound_ratios(row, 100.0, phys)
    t = 200 * phys.dt
    assert r["length_ratio"] == pytest.approx(1.2)
    assert r["time_ratio"] == pytest.approx(t / (100.0 / phys.v_max))
    e_min = (phys.k_d * 100.0**2 / t + phys.idle_power * t) / phys.energy_budget(100.0)
    assert r["energy_ratio"] == pytest.approx(0.5 / e_min)
    # Flying L* straight at v_max takes exactly T_min and costs exactly the bound.
    l_star = phys.v_max * 100 * phys.dt
    fast = _row("a", 1, True, l_star, l_star, 100, 0.0)
    fast["energy_used"] = (phys.k_d * phys.v_max**2 + phys.idle_power) * 100 * phys.dt / (
        phys.energy_budget(100.0)
    )
    r = metrics.bound_ratios(fast, l_star, phys)
    assert r["energy_ratio"] == pytest.approx(1.0)
    assert r["time_ratio"] == pytest.approx(1.0)
    assert math.isnan(metrics.bound_ratios(_row("a", 1, False, 1, 1, 1, 0), 100.0, phys)[
        "length_ratio"
    ])


def test_aggregate_pools_pfr_and_cr_over_steps():
    rows = [_row("a", 1, True, 120.0, 110.0, 100, 0.3), _row("a", 2, False, 50.0, 40.0, 300, 0.1)]
    rows[0]["feasible_fraction"], rows[1]["feasible_fraction"] = 1.0, 0.5
    rows[0]["near_fraction"], rows[1]["near_fraction"] = 0.0, 0.2
    ratios = [metrics.bound_ratios(r, 100.0, PhysicsParams()) for r in rows]
    s = metrics.aggregate(rows, ratios)
    assert (s.n, s.successes, s.collisions) == (2, 1, 1)
    assert s.pfr == pytest.approx((100 * 1.0 + 300 * 0.5) / 400)
    assert s.cr == pytest.approx(300 * 0.2 / 400)
    assert s.path_length_mm == 120.0  # successful episodes only
    assert s.plan_length_mm == pytest.approx(75.0)
    assert s.planning_time_median_s == pytest.approx(2.0)
    assert s.length_ratio == pytest.approx(1.2)
    assert (s.success_lo, s.success_hi) == metrics.wilson_interval(1, 2)


def test_reduction_rate_and_spread():
    assert metrics.reduction_rate(30.0, 40.0) == pytest.approx(0.25)
    assert math.isnan(metrics.reduction_rate(1.0, 0.0))
    mu, sd = metrics.mean_spread([1.0, 2.0, 3.0])
    assert (mu, sd) == (2.0, 1.0)
    assert metrics.mean_spread([4.0]) == (4.0, 0.0)


def _ended(reason):
    row = _row("a", 1, reason == "goal", 60.0, 60.0, 50, 0.2)
    row.update(reason=reason, straight_distance_mm=50.0)
    return row


def test_eval_summary_counts_every_failure_reason():
    # nanonav eval's shares: success plus every failure reason adds up to the whole.
    rows = [_ended(r) for r in ("goal", "collision", "non_finite", "no_path")]
    rep = metrics.eval_summary("a", rows, batch=4, setting={})
    assert (rep["non_finite"], rep["no_path"], rep["collision"]) == (0.25, 0.25, 0.25)
    assert rep["success"] + sum(rep[k] for k in metrics.FAILURES) == pytest.approx(1.0)


def test_robust_failure_table_counts_non_finite_only_where_it_happened():
    from pathlib import Path

    from nanonav.bench.results import Results
    from nanonav.bench.suites.robust import robust_tables

    def failures(reasons):
        rows = [_ended(r) for r in reasons]
        ratios = [metrics.bound_ratios(r, 100.0, PhysicsParams()) for r in rows]
        res = Results(Path("."), {"cells": ["mixed/difficult/100"], "planners": ["a"]}, rows,
                      PhysicsParams(), {("mixed/difficult/100", "a"):
                                        metrics.aggregate(rows, ratios)})
        (table,) = [t for t in robust_tables(res) if t.name == "robust_failures"]
        return table.title, table.rows[0][2]

    assert failures(["goal", "collision", "non_finite"]) == (
        "Failures by condition (collision / timeout / energy / no_path / non_finite, of the "
        "episodes)", "1 / 0 / 0 / 0 / 1")
    assert failures(["goal", "timeout"]) == (
        "Failures by condition (collision / timeout / energy / no_path, of the episodes)",
        "0 / 1 / 0 / 0")
