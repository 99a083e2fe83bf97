"""The benchmark refuses a busy folder and a damaged rows file, and leaves no orphans."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import pytest

from nanonav.bench.rows import RowLog, RowsError, row_key
from nanonav.cli import main
from nanonav.world.files import FolderLock

ROW = {"cell": "mixed/difficult/50", "planner": "astar", "scene_seed": 1, "seed": 0}


def _marked(marker: str) -> list[int]:
    """PIDs of live processes whose environment holds ``marker``."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as f:
                env = f.read()
            with open(f"/proc/{entry}/stat", "rb") as f:
                state = f.read().rsplit(b")", 1)[1].split()[0]
        except OSError:
            continue
        if marker.encode() in env and state != b"Z":
            pids.append(int(entry))
    return pids


def _wait_gone(marker: str, seconds: float = 10.0) -> list[int]:
    deadline = time.monotonic() + seconds
    while (left := _marked(marker)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return left


@pytest.mark.parametrize(("line", "what"), [
    (b'{"cell": "x", "planner": "astar"}', "not a benchmark row"),
    (b"[1, 2, 3]", "not a benchmark row"),
    (b'{"cell": "x", "planner": "a", "scene_seed": "one", "seed": 0}', "not a benchmark row"),
    (b"{not json", "not valid JSON"),
    (b"\xff\xfe", "not valid JSON"),
])
def test_a_line_that_is_not_a_row_is_named_by_file_and_line(tmp_path: Path, line: bytes,
                                                            what: str) -> None:
    path = tmp_path / "rows.jsonl"
    path.write_bytes(json.dumps(ROW).encode() + b"\n" + line + b"\n")
    with pytest.raises(RowsError) as err:
        RowLog(path).load()
    assert str(err.value).startswith(f"{path}:2: {what}") and "\n" not in str(err.value)


def test_a_torn_last_line_is_still_dropped_quietly(tmp_path: Path) -> None:
    path = tmp_path / "rows.jsonl"
    path.write_bytes(json.dumps(ROW).encode() + b'\n{"cell": "x", "pla')
    assert [row_key(r) for r in RowLog(path).load()] == [row_key(ROW)]


def test_bench_and_report_on_a_damaged_rows_file_exit_2(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    argv = ["bench", "--suite", "quick", "--out", str(tmp_path), "--episodes", "1",
            "--planners", "greedy", "--workers", "1", "--no-progress", "--no-report"]
    assert main(argv) == 0
    rows = tmp_path / "rows.jsonl"
    n = len(rows.read_text().splitlines())
    with rows.open("a") as f:
        f.write('{"hello": 1}\n')
    for args in (["report", str(tmp_path), "--no-figures"], argv):
        capsys.readouterr()
        assert main(args) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"{rows}:{n + 1}: not a benchmark row" in err


def test_a_busy_results_folder_is_refused_naming_the_holder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with FolderLock(tmp_path):
        code = main(["bench", "--suite", "quick", "--out", str(tmp_path), "--episodes", "1",
                     "--planners", "greedy", "--workers", "1", "--no-progress", "--no-report"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert f"process {os.getpid()}" in err and str(tmp_path) in err
    assert not (tmp_path / "rows.jsonl").exists()


def test_a_worker_dies_with_its_parent(tmp_path: Path) -> None:
    """The mechanism the pool workers use, on a parent that is killed with SIGKILL."""
    marker = f"NANONAV_TEST_{uuid.uuid4().hex}"
    parent = textwrap.dedent("""
        import subprocess, sys, time
        child = "import os, time; from nanonav.bench.executors import die_with_parent; " \\
                "die_with_parent(os.getppid()); print('ready', flush=True); time.sleep(120)"
        p = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, text=True)
        assert p.stdout.readline().strip() == "ready"
        print(p.pid, flush=True)
        time.sleep(120)
    """)
    proc = subprocess.Popen([sys.executable, "-c", parent], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, marker: "1"})
    try:
        assert proc.stdout is not None
        child = int(proc.stdout.readline())
        assert child in _marked(marker)
    finally:
        proc.kill()
        proc.wait()
    assert _wait_gone(marker, 5.0) == []


@pytest.mark.slow  # about 40 s; test_a_worker_dies_with_its_parent covers the mechanism
def test_kill_9_of_bench_leaves_no_worker_and_the_rerun_completes_each_row_once(
    tmp_path: Path,
) -> None:
    marker = f"NANONAV_TEST_{uuid.uuid4().hex}"
    out = tmp_path / "res"
    cmd = [sys.executable, "-m", "nanonav.cli", "bench", "--suite", "quick", "--out", str(out),
           "--episodes", "6", "--planners", "greedy", "--workers", "2", "--no-progress",
           "--no-report"]
    proc = subprocess.Popen(cmd, env={**os.environ, marker: "1"},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows = out / "rows.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not (rows.exists() and rows.stat().st_size > 0):
        time.sleep(0.1)
    assert len(_marked(marker)) >= 3  # the bench and its two workers
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert _wait_gone(marker) == []
    before = len(RowLog(rows).load())
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    keys = [row_key(json.loads(line)) for line in rows.read_text().splitlines()]
    assert len(keys) == len(set(keys)) == 4 * 6  # 4 cells x 6 scenes, each once
    assert f"{before} already there" in rerun.stdout
