"""Every number of a ``nanonav.scene/2`` file is bounded on reading (issue 28): ``nanonav plan``
either refuses a file with one line naming the field (exit 2), or flies it to a finite,
bounded, truthful result."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest

from nanonav.cli import main
from nanonav.planners import REASONS

#: Every ``/2`` key, each number a leaf the walk edits (a 50 mm workspace; two robots).
BASE: dict[str, Any] = {
    "format": "nanonav.scene/2", "size": 50.0,
    "obstacles": [{"type": "sphere", "center": [25.0, 25.0, 25.0], "radius": 4.0}],
    "start": [5.0, 5.0, 5.0], "goal": [45.0, 45.0, 45.0],
    "noise": {"disturbance_D": 0.01},
    "movers": [
        {"type": "sphere", "center": [25.0, 10.0, 40.0], "radius": 3.0,
         "motion": {"type": "linear", "velocity": [0.3, 0.1, 0.0]}},
        {"type": "sphere", "center": [25.0, 40.0, 10.0], "radius": 3.0,
         "motion": {"type": "oscillate", "amplitude": [0.0, 5.0, 5.0], "period": 20.0,
                    "phase": 0.5}}],
    "robots": [{"start": [5.0, 5.0, 5.0], "goal": [45.0, 45.0, 45.0]},
               {"start": [45.0, 5.0, 5.0], "goal": [5.0, 45.0, 45.0]}],
    "robot_radius": 0.5,
    "limits": {"step_lengths": 4.0, "energy_lengths": 3.0},
}
FLOWS = [
    {"type": "uniform", "velocity": [0.2, -0.1, 0.1]},
    {"type": "poiseuille", "axis": "x", "profile": "slit", "max_speed": 0.4, "normal": "z"},
    {"type": "taylor_green", "speed": 0.3, "wavelength": 40.0},
    {"type": "abc", "speed": 0.3, "wavelength": 40.0, "A": 1.0, "B": 0.8, "C": 0.6},
]
VALUES = [0, -1, math.nan, 1e308, 1e-310]
CONDITIONS = ("flow", "noise", "movers", "robots", "robot_radius", "limits")


def _leaves(value: Any, path: str) -> list[str]:
    """The paths (``movers[1].motion.period``) of every number below ``value``."""
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _leaves(v, f"{path}.{k}" if path else k)]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _leaves(v, f"{path}[{i}]")]
    return [path] if isinstance(value, int | float) and not isinstance(value, bool) else []


def _set(data: dict[str, Any], path: str, value: Any) -> None:
    keys = [int(k) if k.isdigit() else k for k in path.replace("]", "").replace("[", ".")
            .split(".")]
    for k in keys[:-1]:
        data = data[k]
    data[keys[-1]] = value


def _cases() -> list[tuple[int, str]]:
    out = []
    for f, flow in enumerate(FLOWS):
        scene = {**BASE, "flow": flow}
        out += [(f, p) for key in CONDITIONS for p in _leaves({key: scene[key]}, "")
                if f == 0 or p.startswith("flow")]  # the other keys once
    return out


def _finite(value: Any) -> bool:
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return not isinstance(value, float) or math.isfinite(value)


def _strict(line: str) -> dict[str, Any]:
    def refuse(token: str) -> Any:
        raise AssertionError(f"not JSON: {token}")
    return json.loads(line, parse_constant=refuse)


@pytest.mark.parametrize(("flow", "leaf"), _cases())
def test_every_number_is_refused_by_name_or_flies_finite(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], flow: int, leaf: str) -> None:
    field = leaf.split("[")[0] if leaf.endswith("]") else leaf  # velocity[0] -> velocity
    refused = []
    for value in VALUES:
        data = copy.deepcopy({**BASE, "flow": FLOWS[flow]})
        _set(data, leaf, value)
        path = tmp_path / "scene.json"
        path.write_text(json.dumps(data))  # NaN as the token a broken writer would leave
        rc = main(["plan", str(path), "--planner", "greedy", "--json"])
        out, err = capsys.readouterr()
        if rc == 2:
            assert err.count("\n") == 1 and field in err, (value, err)
            refused.append(value)
            continue
        assert rc == 0, (value, err)
        rows = [_strict(line) for line in out.splitlines()]
        assert len(rows) == len(data["robots"])
        for row in rows:
            assert _finite(row), (value, row)
            assert row["reason"] in REASONS and row["success"] == (row["reason"] == "goal")
            assert row["steps"] == len(row["path"]) - 1
            assert all(abs(x) < 1e4 for p in row["path"] for x in p)  # bounded
    assert any(math.isnan(v) for v in refused)  # NaN is never a number a file may hold


@pytest.mark.parametrize(("key", "cap"), [("movers", 1000), ("robots", 1000)])
def test_a_huge_count_is_refused_by_name(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         key: str, cap: int) -> None:
    """Lists the work grows with are capped as the generator caps them (10,000 movers kept
    sipp busy past 150 s, 10,000 robots plan past 240 s): one line, before any flight."""
    data = copy.deepcopy({**BASE, "flow": FLOWS[0]})
    data[key] = [data[key][0]] * 10_000
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(data))
    assert main(["plan", str(path), "--planner", "sipp", "--knowledge", "full", "--json"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{key}: at most {cap} entries, got 10000" in err
