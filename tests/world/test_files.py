"""Atomic writes and folder locks (nanonav.world.files)."""

from __future__ import annotations

import errno
import os
import stat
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
    OutputError,
    atomic_save,
    atomic_write_bytes,
    atomic_write_text,
    check_writable,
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
    with pytest.raises(OutputError, match="is a folder"):
        atomic_write_text(tmp_path / "d", "x")
    assert os.listdir(tmp_path) == ["d"]
    assert os.listdir(tmp_path / "d") == []


def test_a_fifo_is_refused_and_stays_a_fifo(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for attempt in (lambda: atomic_write_text(fifo, "x"), lambda: check_writable(fifo)):
        with pytest.raises(OutputError) as err:
            attempt()
        assert str(err.value) == (f"cannot write {str(fifo)!r} (it is a named pipe (FIFO); "
                                  "only a regular file is replaced: give a file name)")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert os.listdir(tmp_path) == ["pipe"]  # no temp file left


def test_a_symlink_is_followed_and_stays_a_link(tmp_path: Path) -> None:
    real = tmp_path / "data" / "real.json"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    assert check_writable(link) == real
    atomic_write_text(link, "new")
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text() == "new" and not real.is_symlink()
    assert sorted(os.listdir(real.parent)) == ["real.json"]  # no temp file beside either
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    (tmp_path / "to_pipe").symlink_to(fifo)
    with pytest.raises(OutputError, match=r"it links to .*pipe', a named pipe \(FIFO\)"):
        atomic_write_text(tmp_path / "to_pipe", "x")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_check_writable_names_the_path_and_leaves_nothing(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match=r"cannot write '.*file/sub/out.json' \(Not a"):
        check_writable(tmp_path / "file" / "sub" / "out.json")
    assert check_writable(tmp_path / "new" / "deeper" / "out.json")  # the writer makes them
    assert sorted(os.listdir(tmp_path)) == ["file"]  # the probe removed, no folder made
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    with pytest.raises(OutputError, match=r"cannot write .*/a' .*symbolic links"):
        check_writable(tmp_path / "a")


def test_a_failed_write_names_the_target_not_the_temp_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out.json"
    target.write_text("old")

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputError) as err:
        atomic_write_text(target, "new")
    assert str(err.value) == f"cannot write {str(target)!r} (No space left on device)"
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["out.json"]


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
