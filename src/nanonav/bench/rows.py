"""Benchmark rows and the raw results file: one JSON object per line, appended atomically.

Each row is one planner x scene x seed. :func:`row_head` gives the fields every row starts
with (single-robot and swarm rows alike) and :func:`failed_fields` the outcome of a row whose
scene or flight raised. Appends write whole lines in one ``write`` and fsync, so a kill can at
worst leave one torn last line; :meth:`RowLog.load` drops it and :meth:`RowLog.repair` cuts it
off before the next append, so a rerun neither loses a finished row nor writes a duplicate
(rows are keyed by :func:`row_key`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nanonav.world.seeds import run_seed

if TYPE_CHECKING:
    from nanonav.bench.grid import PlannerEntry
    from nanonav.bench.work import Task
    from nanonav.world.scenes import Scene

#: Row fields that depend on the wall clock or the machine; compare rows without them.
TIMING_FIELDS = ("timing", "code")

RowKey = tuple[str, str, int, int]


def scene_id(scene: Scene) -> str:
    """Short content hash of a scene: rows on the same scene share it (pairing is checkable)."""
    return hashlib.sha256(scene.to_json().encode()).hexdigest()[:12]


def row_head(
    task: Task, entry: PlannerEntry, planner: Any, scene_seed: int, seed: int,
    scene: Scene | None,
) -> dict[str, Any]:
    """The fields every row starts with: what ran on which scene, under which configuration."""
    cell = task.cell
    return {
        "suite": task.suite,
        "cell": cell.key,
        "kind": cell.kind,
        "difficulty": cell.difficulty,
        "size": float(cell.size),
        "planner": entry.key,
        "planner_config": entry.config_id(),
        **dict(entry.tags),
        "closed_loop": bool(getattr(planner, "closed_loop", False)),
        "scene_seed": int(scene_seed),
        "seed": int(seed),
        "run_seed": run_seed(scene_seed, seed),
        "scene_id": scene_id(scene) if scene is not None else None,
        "straight_distance_mm": scene.straight_distance if scene is not None else math.nan,
        "config_id": task.config_id,
        "code": dict(task.code),
        "knowledge": task.sensing.level,
    }


def failed_fields(error: str) -> dict[str, Any]:
    """The outcome fields of a row whose scene or flight raised ``error``."""
    return {
        "success": False, "reason": "error", "plan_success": False, "plan_reason": "error",
        "plan_length_mm": math.nan, "plan_clearance_mm": math.nan, "path_length_mm": math.nan,
        "steps": 0, "time_s": 0.0,
        "energy_left": 1.0, "energy_used": 0.0, "feasible_fraction": math.nan,
        "near_fraction": math.nan, "min_clearance_mm": math.nan, "nodes": 0, "waypoints": 0,
        "info": {}, "timing": {"planning_time_s": math.nan}, "error": error,
    }


# ------------------------------------------------------------------ the rows file


class RowsError(ValueError):
    """A line of a rows file is not a row; the message names ``file:line``."""


def row_key(row: Mapping[str, Any]) -> RowKey:
    """What identifies a row: cell, planner, scene seed, run seed."""
    return str(row["cell"]), str(row["planner"]), int(row["scene_seed"]), int(row["seed"])


def comparable(row: Mapping[str, Any]) -> dict[str, Any]:
    """The row without its timing-dependent fields (for comparing executors and reruns)."""
    return {k: v for k, v in row.items() if k not in TIMING_FIELDS}


def json_safe(value: Any) -> Any:
    """``value`` with non-finite floats as None and tuples as lists (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return json_safe(value.item())
    return value


class RowLog:
    """Append-only JSONL file of rows."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)

    def load(self) -> list[dict[str, Any]]:
        """All complete rows, first occurrence of each key; a torn last line is ignored.

        Any other line that is not a row (bad JSON, or JSON without a row's keys) raises
        :class:`RowsError` naming ``file:line``: nanonav never writes one, so it was edited
        or written by something else, and guessing what it meant would falsify the results.
        """
        if not self.path.exists():
            return []
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        lines.pop()  # after the last newline: empty, or a torn line
        rows: list[dict[str, Any]] = []
        seen: set[RowKey] = set()
        for n, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
                key = row_key(row)
            except (json.JSONDecodeError, UnicodeDecodeError):
                raise RowsError(f"{self.path}:{n}: not valid JSON; delete that line (its row "
                                "is rerun) or choose a new --out") from None
            except (KeyError, TypeError, ValueError, OverflowError):
                raise RowsError(f"{self.path}:{n}: not a benchmark row (a row is an object "
                                "with cell, planner, scene_seed and seed); delete that line "
                                "or choose a new --out") from None
            if key not in seen:
                seen.add(key)
                rows.append(row)
        return rows

    def repair(self) -> int:
        """Cut a torn last line off the file; returns the bytes removed."""
        if not self.path.exists():
            return 0
        size = self.path.stat().st_size
        with open(self.path, "rb+") as f:
            if size == 0:
                return 0
            f.seek(-1, os.SEEK_END)
            if f.read(1) == b"\n":
                return 0
            data = self.path.read_bytes()
            keep = data.rfind(b"\n") + 1
            f.truncate(keep)
            f.flush()
            os.fsync(f.fileno())
            return size - keep

    def append(self, rows: Iterable[Mapping[str, Any]]) -> int:
        """Append complete rows in one write and fsync; returns the number written."""
        lines = [json.dumps(json_safe(r), sort_keys=True, allow_nan=False) + "\n" for r in rows]
        if not lines:
            return 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "ab") as f:
            f.write("".join(lines).encode())
            f.flush()
            os.fsync(f.fileno())
        return len(lines)
