"""The compiled kernels' on-disk cache, kept true to the source.

numba's ``cache=True`` keys a kernel's cached machine code on the timestamp of the kernel's
own file only: a kernel that calls (and inlines) a helper from another module keeps its old
code when only the helper's file changes (numba issue #1833; its documentation warns of it).
nanonav's kernels call across modules (the flight kernel inlines the movers' contact test and
the flows' velocity), so an edited helper would silently fly stale code until its caller's file
changed too.

:func:`clear_stale` runs when :mod:`nanonav.world` is imported, before any kernel is loaded. It
fingerprints the contents of every module of the package that defines a kernel and keeps the
fingerprint beside the caches (``__pycache__/nanonav-kernels.json``); when it differs (or there
is none), every nanonav kernel cache is deleted and numba compiles afresh on first use. When
no kernel file's size or modification time has changed, it costs a stat per kernel file.
A package folder this process cannot write (an installed, read-only copy, which nobody edits)
is left alone: numba keeps its caches elsewhere then.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

from nanonav.world.files import atomic_write_text

#: The package's root folder.
PACKAGE_ROOT = Path(__file__).resolve().parent.parent
#: The record of the kernels' fingerprint, in the root's ``__pycache__``.
STAMP = "nanonav-kernels.json"
#: What marks a module that defines a cached kernel: an njit decorator asking for the cache.
_KERNEL = re.compile(rb"@(?:numba\.)?njit\([^)]*cache=True")


def kernel_sources(root: Path) -> list[Path]:
    """The modules below ``root`` that define a cached numba kernel, sorted."""
    return sorted(p for p in root.rglob("*.py") if _KERNEL.search(p.read_bytes()))


def fingerprint(sources: list[Path], root: Path) -> str:
    """A digest of the sources' paths (relative to ``root``) and contents."""
    digest = hashlib.sha256()
    for p in sources:
        digest.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return digest.hexdigest()


def _stat(path: Path) -> list[int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return [st.st_mtime_ns, st.st_size]


def cache_files(root: Path) -> list[Path]:
    """numba's index and data files of the kernels below ``root`` (its ``__pycache__`` folders,
    and ``NUMBA_CACHE_DIR``'s copies of them when that is set)."""
    found = [f for d in root.rglob("__pycache__") for f in d.glob("*.nb[ic]")]
    elsewhere = os.environ.get("NUMBA_CACHE_DIR")
    if elsewhere:
        top = Path(elsewhere)
        found += [f for f in top.rglob("*.nb[ic]") if root.name in f.relative_to(top).parts]
    return found


def clear_stale(root: Path = PACKAGE_ROOT) -> bool:
    """Delete the kernel caches below ``root`` if the kernels' sources changed since they were
    recorded (module docstring); whether it deleted them."""
    if not os.access(root, os.W_OK):
        return False
    stamp = root / "__pycache__" / STAMP
    try:
        recorded = json.loads(stamp.read_text())
        files = dict(recorded["files"])
    except (OSError, ValueError, KeyError, TypeError):
        recorded, files = {}, {}
    if files and all(_stat(root / rel) == st for rel, st in files.items()):
        return False  # no kernel file was touched
    sources = kernel_sources(root)
    digest = fingerprint(sources, root)
    stale = recorded.get("fingerprint") != digest
    if stale:
        for f in cache_files(root):
            f.unlink(missing_ok=True)
    record = {"fingerprint": digest,
              "files": {p.relative_to(root).as_posix(): _stat(p) for p in sources}}
    try:
        stamp.parent.mkdir(exist_ok=True)
        atomic_write_text(stamp, json.dumps(record, indent=1) + "\n")
    except OSError:
        pass  # the caches stay correct; the next import fingerprints again
    return stale
