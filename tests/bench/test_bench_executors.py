"""Executors: the local pool, in-process runs and a real local Ray give identical rows."""

from __future__ import annotations

import pytest

from nanonav.bench.rows import RowLog, comparable, row_key
from nanonav.bench.run import run_suite
from nanonav.bench.suites import get_suite


def _rows(out):
    return sorted((comparable(r) for r in RowLog(out / "rows.jsonl").load()), key=row_key)


@pytest.fixture(scope="module")
def quick_local(tmp_path_factory):
    """The quick suite, one scene per cell, on a local pool of 2 worker processes."""
    out = tmp_path_factory.mktemp("local")
    suite = get_suite("quick").with_options(episodes=1)
    summary = run_suite(suite, out, workers=2, progress=False)
    return suite, out, summary


def test_local_pool_and_in_process_give_identical_rows(quick_local, tmp_path):
    suite, out, summary = quick_local
    rows = _rows(out)
    assert rows, "the quick suite produced no rows"
    ran = {r["planner"] for r in rows}
    assert ran | set(summary.missing_planners) == {p.name for p in suite.planners}
    assert len(rows) == len(ran) * len(suite.cells)
    assert {"astar", "rrtstar"} <= ran  # the classical planners are always there
    by_scene = {}
    for r in rows:  # paired: every planner flew the same scene with the same run seed
        by_scene.setdefault((r["cell"], r["scene_seed"]), set()).add((r["scene_id"], r["run_seed"]))
    assert all(len(v) == 1 for v in by_scene.values())
    run_suite(suite, tmp_path, workers=1, progress=False)
    assert _rows(tmp_path) == rows


def test_ray_executor_gives_identical_rows(quick_local, tmp_path):
    import ray

    suite, out, _ = quick_local
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        summary = run_suite(suite, tmp_path, executor="ray", progress=False)
        assert ray.is_initialized()  # a Ray the caller started is left running
    finally:
        ray.shutdown()
    assert summary.rows_written == len(_rows(out))
    assert _rows(tmp_path) == _rows(out)
