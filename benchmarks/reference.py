"""A fixed reference workload timed beside every benchmark figure, so that a slower machine can
be told apart from slower code.

Two pieces of work that nanonav's code never changes: a compiled scalar loop (numba; what the
simulator's kernels are made of) and a NumPy sort of 2**20 float64 values (memory-bound library
code). Each is timed as the best of several repeats; a benchmark prints them next to its own
figures. Comparing two runs: divide each figure by the reference of its own run first.

    .venv/bin/python benchmarks/reference.py
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
from numba import njit

N_LOOP = 20_000_000
N_SORT = 1 << 20


@njit(cache=True)
def _loop(n: int) -> float:
    acc = 0.0
    x = 0.5
    for _ in range(n):
        x = x * 1.0000001 + 1e-9
        acc += math.sqrt(x)
    return acc


def reference(repeats: int = 5) -> dict[str, float]:
    """Best-of-``repeats`` times (ms) of the compiled loop and the NumPy sort."""
    _loop(10)  # load (or compile) outside the timing
    data = np.random.default_rng(0).random(N_SORT)
    loop = sort = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        _loop(N_LOOP)
        loop = min(loop, time.perf_counter() - t)
        t = time.perf_counter()
        np.sort(data)
        sort = min(sort, time.perf_counter() - t)
    return {"loop_ms": 1e3 * loop, "sort_ms": 1e3 * sort,
            "load_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan}


def reference_line() -> str:
    """One line to print beside a benchmark's figures."""
    r = reference()
    return (f"reference workload: compiled loop ({N_LOOP:,} iterations) {r['loop_ms']:.1f} ms, "
            f"NumPy sort (2^20 floats) {r['sort_ms']:.1f} ms, load average {r['load_1min']:.1f}")


if __name__ == "__main__":
    print(reference_line())
