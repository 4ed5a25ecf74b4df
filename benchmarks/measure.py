"""Stopwatch and memory helpers for the benchmarks (wall clock allowed here only)."""
from __future__ import annotations

import gc
import resource
import sys
import time
from typing import Callable


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far, MB (Linux ru_maxrss is in KiB)."""
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kib / 1024.0 if sys.platform != "darwin" else kib / 1024.0 / 1024.0


def timed(fn: Callable[[], object], repeat: int = 3) -> tuple[float, float]:
    """Best-of-``repeat`` (wall s, CPU s) of ``fn()``; GC stays on (it runs in real use too)."""
    best_wall, best_cpu = float("inf"), float("inf")
    for _ in range(repeat):
        gc.collect()
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        w, c = time.perf_counter() - w0, time.process_time() - c0
        if w < best_wall:
            best_wall, best_cpu = w, c
    return best_wall, best_cpu


def now_s() -> float:
    """Monotonic wall time, s."""
    return time.perf_counter()


def cpu_s() -> float:
    """CPU time of this process, s (all threads)."""
    return time.process_time()


def ratio(a: float | None, b: float | None) -> float | None:
    """a / b, None when either is missing or b is 0."""
    if a is None or b is None or b == 0:
        return None
    return a / b
