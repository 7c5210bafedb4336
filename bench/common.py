"""Timing helpers shared by the benchmarks: medians of repeated runs, in one process."""

from __future__ import annotations

import platform
import statistics
import time
import tracemalloc

__all__ = ["cpu_time", "machine", "median_time", "peak_memory_mb"]


def median_time(fn, number: int, repeat: int = 7, timer=time.perf_counter) -> float:
    """Median over ``repeat`` runs of the time per call of ``fn`` (s), each run ``number`` calls.

    ``timer``: ``time.perf_counter`` (wall time, the default) or ``time.process_time``
    (CPU time of this process: what the code costs, without the time the scheduler gives
    to other processes on a shared machine).
    """
    fn()  # warm-up
    runs = []
    for _ in range(repeat):
        t0 = timer()
        for _ in range(number):
            fn()
        runs.append((timer() - t0) / number)
    return statistics.median(runs)


def cpu_time(fn, number: int, repeat: int = 7) -> float:
    """:func:`median_time` in CPU time of this process (s per call)."""
    return median_time(fn, number, repeat, time.process_time)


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

    load = f", load average {os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else ""
    cpu = platform.processor() or platform.machine()
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}{load}"
