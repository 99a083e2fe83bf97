"""Durable files: atomic writes and exclusive folder locks (the one home for both).

Atomic writes go to a temporary file in the target's folder, are flushed and fsynced, get the
usual permissions (0666 less the umask, not the temp file's private 0600), are renamed over the
target and the folder is fsynced, so after a crash or ``kill -9`` a reader sees the old file or
the new one, never half of one, and a finished write survives a power cut. A failed write
leaves the old file and no temp file behind.

:class:`FolderLock` makes one process the only writer of an output folder (a training run, a
benchmark's results). The lock is an ``flock`` on ``FOLDER/.nanonav.lock``: the kernel drops it
when the holder exits in any way, ``kill -9`` included, so a dead holder never keeps a folder
locked. The file holds the holder's PID and command, which the refusal names.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

LOCK_NAME = ".nanonav.lock"


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: The process umask, read once (reading it means setting it, which is not thread safe).
_UMASK = _umask()


def fsync_dir(folder: str | os.PathLike[str]) -> None:
    """fsync a folder so that a rename or a new file in it is on disk (no-op where the OS
    cannot open folders)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _check_target(target: Path) -> None:
    if target.is_dir():
        raise IsADirectoryError(f"{str(target)!r} is a folder; give a file name inside it")


@contextlib.contextmanager
def atomic_writer(path: str | os.PathLike[str], mode: str = "wb",
                  encoding: str | None = None) -> Iterator[IO[Any]]:
    """Open a temp file beside ``path`` for writing; on a clean exit it replaces ``path``
    atomically (fsync of the file and the folder). For writers that stream (``np.savez``,
    ``savefig``). ``mode`` is ``"wb"`` or ``"w"``. Parent folders are created."""
    if mode not in ("wb", "w"):
        raise ValueError(f"mode: must be 'wb' or 'w', got {mode!r}")
    target = Path(path)
    _check_target(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        kwargs = {"encoding": encoding or "utf-8"} if mode == "w" else {}
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fchmod(fh.fileno(), 0o666 & ~_UMASK)
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_dir(target.parent)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically and durably (see the module docstring)."""
    with atomic_writer(path, "wb") as fh:
        fh.write(data)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically and durably (see the module docstring)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_save(path: str | os.PathLike[str], write: Callable[[IO[bytes]], Any]) -> None:
    """Call ``write(fh)`` on a binary temp file and move it to ``path`` atomically."""
    with atomic_writer(path, "wb") as fh:
        write(fh)


# ------------------------------------------------------------------------- folder locks


class FolderLockedError(ValueError):
    """Another live process holds the folder; the message names the folder and the holder."""


class FolderLock:
    """An exclusive, non-blocking lock on an output folder (use as a context manager).

    ``acquire`` creates the folder if needed and raises :class:`FolderLockedError` at once when
    another process holds it (``out: folder 'runs/a' is in use by process 4242 (nanonav
    train ...)``). The lock lives as long as the process (or until :meth:`release`); the lock
    file stays behind, empty, and means nothing once its holder is gone.
    """

    def __init__(self, folder: str | os.PathLike[str], what: str = "out") -> None:
        self.folder = Path(folder)
        self.what = what
        self.path = self.folder / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> FolderLock:
        if self._fd is not None:
            return self
        if self.folder.exists() and not self.folder.is_dir():
            raise FolderLockedError(f"{self.what}: {str(self.folder)!r} is a file, not a "
                                    "folder; choose a folder")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666 & ~_UMASK)
        except OSError as exc:
            raise FolderLockedError(f"{self.what}: cannot write to folder {str(self.folder)!r} "
                                    f"({exc.strerror}); choose a writable folder") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(fd, 4096).decode("utf-8", "replace").strip()
            os.close(fd)
            who = f"process {holder}" if holder else "another process"
            raise FolderLockedError(
                f"{self.what}: folder {str(self.folder)!r} is in use by {who}; wait for it "
                "to finish or choose another folder") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} ({_command()})\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.ftruncate(self._fd, 0)
        os.close(self._fd)  # closing the descriptor drops the flock
        self._fd = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _command() -> str:
    """A short form of this process's command line for the lock file."""
    argv = [Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python", *sys.argv[1:]]
    text = " ".join(argv)
    return text if len(text) <= 120 else text[:117] + "..."
