"""Durable files: atomic writes and exclusive folder locks (the one home for both).

Atomic writes go to a temporary file in the target's folder, are flushed and fsynced, get the
usual permissions (0666 less the umask, not the temp file's private 0600), are renamed over the
target and the folder is fsynced, so after a crash or ``kill -9`` a reader sees the old file or
the new one, never half of one, and a finished write survives a power cut. A failed write
leaves the old file and no temp file behind.

What a write may replace: a regular file, or nothing yet. A target that exists and is not a
regular file (a folder, a device such as ``/dev/null``, a FIFO, a socket) is refused, since
renaming over it would put a regular file in its place. A symlink is followed: the file it
points to is replaced and the link stays a link (a link to something that is not a regular
file is refused as that thing is). Every failure is an :class:`OutputError` that names the
path the caller gave and the reason, never the hidden temp file; :func:`check_writable` runs
the same checks, and probes that a file can be created in the folder, before any long work.

:class:`FolderLock` makes one process the only writer of an output folder (a training run, a
benchmark's results). The lock is an ``flock`` on ``FOLDER/.nanonav.lock``: the kernel drops it
when the holder exits in any way, ``kill -9`` included, so a dead holder never keeps a folder
locked. The file holds the holder's PID and command, which the refusal names.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import stat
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


class OutputError(OSError, ValueError):
    """A file cannot be written where asked: ``cannot write 'PATH' (reason)``, PATH as the
    caller gave it (a command prefixes its option: ``-o/--out: cannot write ...``). An
    ``OSError`` (what a failed write has always raised) and a ``ValueError`` (bad output
    paths are bad input: the command line exits 2)."""


def _what(mode: int) -> str | None:
    """What a file of ``mode`` is, when a write must not replace it (None: a regular file)."""
    if stat.S_ISREG(mode):
        return None
    return ("a folder" if stat.S_ISDIR(mode) else "a named pipe (FIFO)" if stat.S_ISFIFO(mode)
            else "a character device" if stat.S_ISCHR(mode) else "a block device"
            if stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "not a regular file")


def write_target(path: str | os.PathLike[str]) -> Path:
    """The file a write to ``path`` replaces: ``path`` itself, or the file a symlink there
    points to (the link stays). :class:`OutputError` when that exists and is not a regular
    file, or cannot be looked at (a symlink loop, a file where a folder should be)."""
    given = Path(path)
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise OutputError(f"cannot write {str(given)!r} ({exc.strerror or exc})") from None
    what = _what(mode)
    if what is not None:
        it = "it is" if target == given else f"it links to {str(target)!r},"
        fix = ("give a file name inside it" if stat.S_ISDIR(mode)
               else "only a regular file is replaced: give a file name")
        raise OutputError(f"cannot write {str(given)!r} ({it} {what}; {fix})")
    return target


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Check now, before long work, that ``path`` could be written: what :func:`write_target`
    refuses, and a folder where no file can be created (probed by creating and removing a
    file in the target's folder, or the nearest existing folder above it when the writer
    would create the rest). Leaves nothing behind; returns :func:`write_target`'s file."""
    target = write_target(path)
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise OutputError(f"cannot write {str(path)!r} ({str(folder)!r} is not a folder)")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".nanonav-probe.", suffix=".tmp")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"cannot write {str(path)!r} (cannot create a file in "
                          f"{str(folder)!r}: {exc.strerror or exc})") from None
    return target


@contextlib.contextmanager
def atomic_writer(path: str | os.PathLike[str], mode: str = "wb",
                  encoding: str | None = None) -> Iterator[IO[Any]]:
    """Open a temp file beside ``path`` (beside the file a symlink there points to) for
    writing; on a clean exit it replaces that file atomically (fsync of the file and the
    folder). For writers that stream (``np.savez``, ``savefig``). ``mode`` is ``"wb"`` or
    ``"w"``. Parent folders are created. The module docstring says what may be replaced;
    failures of the writer's own steps are :class:`OutputError`."""
    if mode not in ("wb", "w"):
        raise ValueError(f"mode: must be 'wb' or 'w', got {mode!r}")
    target = write_target(path)

    def failed(exc: OSError, where: str = "") -> OutputError:
        return OutputError(f"cannot write {str(path)!r} ({where}{exc.strerror or exc})")

    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise failed(exc, f"cannot create a file in {str(target.parent)!r}: ") from None
    try:
        kwargs = {"encoding": encoding or "utf-8"} if mode == "w" else {}
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            try:
                fh.flush()
                os.fchmod(fh.fileno(), 0o666 & ~_UMASK)
                os.fsync(fh.fileno())
            except OSError as exc:
                raise failed(exc) from None
        write_target(path)  # again: it may have become something else meanwhile
        try:
            os.replace(tmp, target)
        except OSError as exc:
            raise failed(exc) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_dir(target.parent)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically and durably (see the module docstring)."""
    with atomic_writer(path, "wb") as fh:
        try:
            fh.write(data)
        except OSError as exc:  # a full disk, a quota
            raise OutputError(f"cannot write {str(path)!r} ({exc.strerror or exc})") from None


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
