"""Shared timing helper of the benchmark scripts (run them as ``python bench/<name>.py``)."""
from __future__ import annotations

import time


def best_of(fn, repeat: int):
    """Smallest wall time of ``repeat`` calls of ``fn`` [s], and the last result."""
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out
