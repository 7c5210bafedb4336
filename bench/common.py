"""Timing helpers shared by the benchmarks: medians of repeated runs, in one process."""

from __future__ import annotations

import platform
import statistics
import time
import tracemalloc

__all__ = ["machine", "median_time", "peak_memory_mb"]


def median_time(fn, number: int, repeat: int = 7) -> float:
    """Median over ``repeat`` runs of the time per call of ``fn`` (s), each run ``number`` calls."""
    fn()  # warm-up
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number)
    return statistics.median(runs)


def peak_memory_mb(fn) -> float:
    """Peak Python-traced memory (MB) during one call of ``fn`` (numpy buffers included)."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 1e6
    finally:
        tracemalloc.stop()


def machine() -> str:
    """One line describing the machine."""
    import os

    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
