"""The kernel cache is dropped when a kernel's source changes, in any module (numba alone
notices only the caller's own file)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from nanonav.world import jitcache

KERNEL = "from numba import njit\n\n\n@njit(cache=True)\ndef f(x):\n    return x + {}\n"


def _package(tmp_path: Path) -> Path:
    """A package with a kernel module, a helper kernel in another module, a plain module, and
    numba cache files for both kernel modules."""
    root = tmp_path / "nanonav"
    (root / "sub").mkdir(parents=True)
    (root / "caller.py").write_text(KERNEL.format(1))
    (root / "sub" / "helper.py").write_text(KERNEL.format(2).replace("cache=True",
                                                                     'cache=True, inline="always"'))
    (root / "plain.py").write_text("VALUE = 1\n")
    _caches(root)
    return root


def _caches(root: Path) -> list[Path]:
    made = []
    for folder, stem in ((root, "caller.f-4"), (root / "sub", "helper.f-4")):
        (folder / "__pycache__").mkdir(exist_ok=True)
        for ext in ("nbi", "nbc"):
            made.append(folder / "__pycache__" / f"{stem}.py311.{ext}")
            made[-1].write_bytes(b"compiled")
    return made


def test_kernel_modules_are_found_by_their_decorator(tmp_path: Path) -> None:
    root = _package(tmp_path)
    assert jitcache.kernel_sources(root) == [root / "caller.py", root / "sub" / "helper.py"]
    # The package's own: the flight kernels and the movers' contact test they inline.
    ours = {p.relative_to(jitcache.PACKAGE_ROOT).as_posix()
            for p in jitcache.kernel_sources(jitcache.PACKAGE_ROOT)}
    assert {"world/kernels.py", "world/conditions/movers.py", "world/conditions/flows.py",
            "planners/grid.py"} <= ours
    assert "world/jitcache.py" not in ours


def test_caches_without_a_record_are_dropped_then_kept_while_nothing_changes(
        tmp_path: Path) -> None:
    root = _package(tmp_path)
    assert jitcache.clear_stale(root)  # caches nobody vouched for
    assert not jitcache.cache_files(root)
    made = _caches(root)
    assert not jitcache.clear_stale(root)
    assert all(p.exists() for p in made)


def test_an_edited_helper_in_another_module_drops_every_cache(tmp_path: Path) -> None:
    root = _package(tmp_path)
    jitcache.clear_stale(root)
    made = _caches(root)
    helper = root / "sub" / "helper.py"
    helper.write_text(helper.read_text().replace("x + 2", "x + 3"))
    assert jitcache.clear_stale(root)
    assert not any(p.exists() for p in made)  # the caller's cache too


def test_a_touched_but_unchanged_source_or_an_edited_plain_module_keeps_the_caches(
        tmp_path: Path) -> None:
    root = _package(tmp_path)
    jitcache.clear_stale(root)
    made = _caches(root)
    caller = root / "caller.py"
    st = caller.stat()
    os.utime(caller, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))  # a checkout's new stamp
    (root / "plain.py").write_text("VALUE = 2\n")
    assert not jitcache.clear_stale(root)
    assert all(p.exists() for p in made)
    assert not jitcache.clear_stale(root)  # and the new stamp was recorded


def test_a_broken_record_counts_as_none(tmp_path: Path) -> None:
    root = _package(tmp_path)
    jitcache.clear_stale(root)
    (root / "__pycache__" / jitcache.STAMP).write_text("{not json")
    made = _caches(root)
    assert jitcache.clear_stale(root)
    assert not any(p.exists() for p in made)


def test_caches_under_numba_cache_dir_are_dropped_too(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    root = _package(tmp_path)
    elsewhere = tmp_path / "cache" / "nanonav" / "sub"
    elsewhere.mkdir(parents=True)
    ours, theirs = elsewhere / "helper.f-4.py311.nbc", tmp_path / "cache" / "other.g-1.nbc"
    ours.write_bytes(b"compiled")
    theirs.write_bytes(b"compiled")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert jitcache.clear_stale(root)
    assert not ours.exists() and theirs.exists()
