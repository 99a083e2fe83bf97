"""Atomic writes and folder locks (nanonav.world.files)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from nanonav.world.files import (
    LOCK_NAME,
    FolderLock,
    FolderLockedError,
    atomic_save,
    atomic_write_bytes,
    atomic_write_text,
)


def test_atomic_write_fsyncs_the_file_and_the_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    synced: list[bool] = []
    real = os.fsync

    def spy(fd: int) -> None:
        synced.append(os.path.isdir(f"/proc/self/fd/{fd}"))
        real(fd)

    monkeypatch.setattr(os, "fsync", spy)
    atomic_write_bytes(tmp_path / "x.bin", b"abc")
    assert (tmp_path / "x.bin").read_bytes() == b"abc"
    assert synced == [False, True]  # the file, then its folder (the rename)


def test_atomic_write_to_a_folder_is_refused_and_leaves_nothing(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError, match="is a folder"):
        atomic_write_text(tmp_path / "d", "x")
    assert os.listdir(tmp_path) == ["d"]
    assert os.listdir(tmp_path / "d") == []


def test_atomic_save_streams_and_cleans_up_on_error(tmp_path: Path) -> None:
    target = tmp_path / "a.npz"
    atomic_save(target, lambda fh: np.savez(fh, a=np.arange(3)))
    with np.load(target) as z:
        assert z["a"].tolist() == [0, 1, 2]

    def broken(fh: object) -> None:
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        atomic_save(target, broken)
    assert os.listdir(tmp_path) == ["a.npz"]  # old file kept, no temp file


def test_folder_lock_refuses_a_second_holder_and_names_it(tmp_path: Path) -> None:
    with FolderLock(tmp_path / "run") as lock:
        assert lock.held
        assert (tmp_path / "run" / LOCK_NAME).read_text().startswith(f"{os.getpid()} (")
        with pytest.raises(FolderLockedError) as err:
            FolderLock(tmp_path / "run").acquire()
        msg = str(err.value)
        assert "\n" not in msg and "run" in msg and f"process {os.getpid()}" in msg
    FolderLock(tmp_path / "run").acquire().release()  # free again after release


def test_a_killed_holder_does_not_keep_the_folder_locked(tmp_path: Path) -> None:
    code = textwrap.dedent(f"""
        import os, sys, time
        from nanonav.world.files import FolderLock
        FolderLock({str(tmp_path)!r}).acquire()
        print("locked", flush=True)
        time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
        with pytest.raises(FolderLockedError, match=f"process {proc.pid}"):
            FolderLock(tmp_path).acquire()
    finally:
        proc.kill()
        proc.wait()
    assert (tmp_path / LOCK_NAME).read_text().startswith(str(proc.pid))  # stale content
    with FolderLock(tmp_path):  # ... that does not lock anything
        pass


def test_folder_lock_on_a_file_or_an_unwritable_folder_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    with pytest.raises(FolderLockedError, match="is a file"):
        FolderLock(tmp_path / "f").acquire()
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):  # root ignores permissions
            pytest.skip("running as root")
        with pytest.raises(FolderLockedError, match="cannot write"):
            FolderLock(ro).acquire()
    finally:
        ro.chmod(0o700)
