"""The swarm suite (issue 14): its grid, one row per swarm scene, resume, and its tables."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from dataclasses import replace

import pytest

from nanonav.bench import run as bench_run
from nanonav.bench.report import render
from nanonav.bench.rows import RowLog, comparable, row_key
from nanonav.bench.suites import SWARM_LARGE_EPISODES, get_suite
from nanonav.bench.swarm import astar_length_sum, swarm_reason
from nanonav.bench.work import scene_for
from nanonav.planners import fly_swarm, make_planner
from nanonav.planners.swarm.summary import swarm_summary
from nanonav.world.generators import EVAL_SEED_OFFSET
from nanonav.world.seeds import run_seed

NAVIGATORS = ["independent", "prioritized", "orca", "sgidqn", "sgidqn-bare", "gidqn"]


def _tiny():
    """K = 2 and 8, simple scenes: random endpoints calm, and swap; 2 scenes per cell."""
    suite = get_suite("swarm").with_options(episodes=2)
    keep = tuple(c for c in suite.cells if c.difficulty == "simple"
                 and dict(c.conditions)["robots"] in (2, 8) and "flow" not in dict(c.conditions))
    return replace(suite, cells=keep)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("swarm")
    summary = bench_run.run_suite(_tiny(), out, workers=1, progress=False)
    return out, summary, RowLog(out / "rows.jsonl").load()


def _sorted(rows):
    return sorted((comparable(r) for r in rows), key=row_key)


def test_the_suite_covers_the_issue_grid() -> None:
    suite = get_suite("swarm")
    assert [p.key for p in suite.planners] == NAVIGATORS
    assert suite.seed_base >= EVAL_SEED_OFFSET and suite.split == "test"  # held-out scenes
    grid = {(dict(c.conditions)["robots"], c.difficulty, dict(c.conditions)["robot_layout"],
             dict(c.conditions).get("flow", "none")) for c in suite.cells}
    for k in (2, 8, 32, 128):
        for level in ("simple", "difficult"):
            assert {(k, level, "random", "none"), (k, level, "random", "abc"),
                    (k, level, "swap", "none")} <= grid
    for c in suite.cells:
        cond = dict(c.conditions)
        assert c.size == 100.0
        if cond.get("flow") == "abc":
            assert cond["flow_speed"] == pytest.approx(0.3)
        # Every cell flies the suite's 100 scenes, the 128-robot ones fewer (their cost).
        assert c.episodes == (SWARM_LARGE_EPISODES if cond["robots"] == 128 else None)
    tasks = bench_run.build_tasks(suite, set(), suite.planners, suite.cells, {})
    scenes = {}
    for t in tasks:
        scenes.setdefault(t.cell.key, set()).update(t.scene_seeds)
    for c in suite.cells:
        assert len(scenes[c.key]) == (c.episodes or suite.episodes)


def test_one_row_per_swarm_scene_and_navigator(tiny_run) -> None:
    _, summary, rows = tiny_run
    cells = _tiny().cells
    assert summary.rows_written == len(rows) == len(cells) * 2 * len(NAVIGATORS)
    assert not summary.missing_planners and not summary.missing_cells
    for r in rows:
        k = dict(next(c for c in cells if c.key == r["cell"]).conditions)["robots"]
        assert r["robots"] == k and 0 <= r["reached"] <= k
        assert r["success"] == r["all_reached"] == (r["reached"] == k)
        assert sum(r["robot_reasons"].values()) == k
        assert r["robot_reasons"].get("robot", 0) == r["robot_collisions"]
        assert r["reason"] == swarm_reason(Counter(r["robot_reasons"]))
        assert r["length_ratio"] == pytest.approx(r["flown_mm"] / r["astar_mm"])
        assert r["path_length_mm"] == r["flown_mm"] and r["time_s"] == r["makespan_s"]
        assert r["decisions"] > 0 and r["timing"]["ms_per_decision_robot"] > 0
        assert "trajectory" not in r  # swarm rows stay small
    # Swap pairs cross head-on: the uncoordinated baseline touches, the coordinated never.
    swap = [r for r in rows if r["robot_layout"] == "swap"]
    assert all(r["robot_collisions"] > 0 for r in swap if r["planner"] == "independent")
    assert all(r["robot_collisions"] == 0 and r["all_reached"]
               for r in rows if r["planner"] != "independent")


def test_a_row_is_its_swarm_flight(tiny_run) -> None:
    """The row's figures are swarm_summary's of the same flight, flown again from its seeds."""
    _, _, rows = tiny_run
    cell = next(c for c in _tiny().cells if dict(c.conditions)["robots"] == 8)
    row = next(r for r in rows if r["cell"] == cell.key and r["planner"] == "orca")
    scene = scene_for(cell, row["scene_seed"])
    flown = fly_swarm(make_planner("orca"), scene, run_seed(row["scene_seed"], row["seed"]))
    s = swarm_summary(flown)
    for key in ("robots", "reached", "all_reached", "robot_collisions", "makespan_s"):
        assert row[key] == s[key]
    assert row["flown_mm"] == pytest.approx(s["flown_mm"])
    astar = make_planner("astar")
    from nanonav.world.conditions.robots import robot_scene

    ref = sum(astar.plan(robot_scene(scene, k)).length_mm for k in range(8))
    assert astar_length_sum(cell, row["scene_seed"]) == pytest.approx(ref)


def test_resume_after_a_kill_loses_nothing(tiny_run, tmp_path) -> None:
    out, _, rows = tiny_run
    full = _sorted(rows)
    lines = (out / "rows.jsonl").read_bytes().splitlines(keepends=True)
    # A kill during the fifth write: four rows complete, the fifth torn half way.
    (tmp_path / "rows.jsonl").write_bytes(b"".join(lines[:4]) + lines[4][: len(lines[4]) // 2])
    (tmp_path / "manifest.json").write_text((out / "manifest.json").read_text())
    again = bench_run.run_suite(_tiny(), tmp_path, workers=1, progress=False)
    assert again.rows_skipped == 4 and again.rows_written == len(full) - 4
    text = (tmp_path / "rows.jsonl").read_text()
    assert len(text.splitlines()) == len(full) and all(json.loads(x) for x in text.splitlines())
    assert _sorted(RowLog(tmp_path / "rows.jsonl").load()) == full  # the same rows


def rows_of(rows, planner):
    return [r for r in rows if r["planner"] == planner]


def test_the_swarm_tables_render(tiny_run) -> None:
    out, _, rows = tiny_run
    report = render(out, figures=False).read_text()
    table = (out / "tables" / "swarm.md").read_text()
    lines = [x for x in table.splitlines() if x.startswith("| K=")]
    assert len(lines) == len(_tiny().cells) * len(NAVIGATORS)
    swap_ind = next(x for x in lines if x.startswith("| K=2 swap") and "independent" in x)
    assert "| 2 | 0.0 [" in swap_ind  # 2 scenes, none with every robot home
    targets = (out / "tables" / "swarm_targets.md").read_text()
    collisions = next(x for x in targets.splitlines() if x.startswith("| zero robot-robot"))
    assert collisions.rstrip().endswith("| yes |")
    assert "| compute per decision per robot under 1 ms at K = 128 | n/a | no data |" in targets
    assert "Swarms: all reached" in report and "Swarm targets (issue 14)" in report
    met = list(csv.DictReader(io.StringIO((out / "tables" / "swarm_targets.csv").read_text())))
    assert len(met) == 5 and met[0]["met"] == "yes" and met[3]["met"] == "no data"
    learned = rows_of(rows, "sgidqn")
    assert met[4]["target"].startswith("(no target) the learned decentralised navigator")
    assert met[4]["measured"].startswith(
        f"{sum(r['robot_collisions'] for r in learned)} robots touched in ")
    raw = list(csv.DictReader(io.StringIO((out / "tables" / "swarm.csv").read_text())))
    assert len(raw) == len(lines)
    first = _tiny().cells[0].key
    assert raw[0]["cell"] == first and raw[0]["planner"] == "independent"
    assert float(raw[0]["all_reached"]) == pytest.approx(sum(
        r["all_reached"] for r in rows if r["cell"] == first and r["planner"] == "independent") / 2)


_RUN_TINY = """
import sys
from dataclasses import replace
from nanonav.bench.run import run_suite
from nanonav.bench.suites import get_suite
suite = get_suite("swarm").with_options(episodes=2)
keep = tuple(c for c in suite.cells if c.difficulty == "simple"
             and dict(c.conditions)["robots"] in (2, 8) and "flow" not in dict(c.conditions))
run_suite(replace(suite, cells=keep), sys.argv[1], workers=1, progress=False)
"""


def test_a_kill_9_mid_run_then_a_rerun_gives_every_row_once(tiny_run, tmp_path) -> None:
    """A real SIGKILL of a running swarm suite (after its first task's rows), then a rerun:
    every row once, and the same rows as the uninterrupted run."""
    _, _, rows = tiny_run
    out = tmp_path / "killed"
    cmd = [sys.executable, "-c", _RUN_TINY, str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    path = out / "rows.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (path.exists() and path.stat().st_size > 0):
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = len(RowLog(path).load())
    assert 0 < before < len(rows)
    subprocess.run(cmd, check=True, timeout=300)
    keys = [row_key(json.loads(x)) for x in path.read_text().splitlines()]
    assert len(keys) == len(set(keys)) == len(rows)
    assert _sorted(RowLog(path).load()) == _sorted(rows)


def test_a_failing_swarm_flight_is_an_error_row_and_the_tables_still_render(
    tmp_path, monkeypatch
) -> None:
    from nanonav.bench import swarm as bench_swarm

    real = bench_swarm._fly

    def flaky(planner, entry, task, scene, seed):
        if entry.key == "orca":
            raise RuntimeError("solver blew up")
        return real(planner, entry, task, scene, seed)

    monkeypatch.setattr(bench_swarm, "_fly", flaky)
    suite = replace(_tiny(), cells=_tiny().cells[:1]).with_options(episodes=1)
    bench_run.run_suite(suite, tmp_path, workers=1, progress=False)
    rows = {r["planner"]: r for r in RowLog(tmp_path / "rows.jsonl").load()}
    assert rows["orca"]["reason"] == "error" and "solver blew up" in rows["orca"]["error"]
    assert rows["independent"]["reason"] != "error"
    render(tmp_path, figures=False)
    raw = {r["planner"]: r for r in csv.DictReader(
        io.StringIO((tmp_path / "tables" / "swarm.csv").read_text()))}
    assert raw["orca"]["errors"] == "1" and raw["orca"]["all_reached"] == "0"
    assert raw["independent"]["errors"] == "0"
