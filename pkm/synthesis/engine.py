"""Evaluations on Dask (``dask.distributed``), or in this process.

:class:`Engine` evaluates batches of designs (several designs per Dask task,
about four tasks per worker) and returns their records in the order asked,
whatever order they finish in, so a run does not depend on the number of
workers. It keeps every record it has seen by parameter vector: a design asked
for again (a resumed run replaying its optimiser) is not evaluated again. Each
record is handed to ``on_record`` as it arrives (the run appends it to its
journal) and counted on a tqdm bar with the rate in designs/s.

- ``Engine(workers=N)``: a ``LocalCluster`` of N worker processes (one thread
  each) on 127.0.0.1, no dashboard, started here and closed by :meth:`close`;
- ``Engine(scheduler="tcp://HOST:PORT")``: an existing cluster (``dask scheduler``
  and ``dask worker tcp://HOST:PORT`` on each machine); nothing is started or closed
  but the client;
- ``Engine(workers=0)``: in this process, no Dask (small runs, notebooks).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence

from pkm.errors import PkmError
from pkm.synthesis.parametric import require
from pkm.util.text import brief

__all__ = ["Engine", "key_of"]


#: local clusters of this process not yet closed (ids of their engines)
_LIVE: set[int] = set()
_STATE: dict[str, bool] = {}


#: most designs in one Dask task
CHUNK_MAX = 16


def _run_chunk(fn: Callable, problem, xs: list) -> list[dict]:
    """``fn(problem, x)`` for each x of a chunk (one Dask task)."""
    return [fn(problem, x) for x in xs]


def key_of(x) -> tuple[float, ...]:
    """The cache key of a parameter vector (exact floats)."""
    return tuple(float(v) for v in x)


class Engine:
    """Where the evaluations run.

    Args:
        workers: Worker processes of the local cluster (default the CPU count);
            0 evaluates in this process.
        scheduler: Address of an existing Dask scheduler instead (``tcp://HOST:PORT``).
        progress: Draw a tqdm bar on stderr (a terminal only).
        on_record: Called with ``(x, record)`` for each new record, as it arrives.

    Raises:
        PkmError: a bad worker count or address, a scheduler that does not answer,
            or dask[distributed] missing (names the extra).
    """

    def __init__(
        self,
        workers: int | None = None,
        scheduler: str | None = None,
        progress: bool = False,
        on_record: Callable | None = None,
    ):
        self.cluster = None
        self.client = None
        self.cache: dict[tuple, dict] = {}
        #: keys in the order first asked for (not the order finished): the run's table order
        self.order: list[tuple] = []
        self._ordered: set[tuple] = set()
        self.on_record = on_record
        self.progress = progress
        self.evaluated = 0
        self.seconds = 0.0
        if scheduler is not None:
            if not isinstance(scheduler, str) or "://" not in scheduler:
                raise PkmError(f"--scheduler must be an address such as tcp://HOST:PORT, got {brief(scheduler)}")
            distributed = require("distributed", "--scheduler")
            try:
                self.client = distributed.Client(scheduler, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise PkmError(f"no Dask scheduler answers at {brief(scheduler)}: {brief(str(exc), 200)}") from None
            self.workers = len(self.client.scheduler_info().get("workers", {}))
            self.where = scheduler
            return
        n = (os.cpu_count() or 1) if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 0 or n > 256:
            raise PkmError(f"--workers must be an integer in [0, 256], got {brief(workers)}")
        self.workers = n
        self.where = "this process" if n == 0 else f"LocalCluster of {n} worker process(es) on 127.0.0.1"
        if n == 0:
            return
        distributed = require("distributed", "distributed evaluation")
        from multiprocessing import resource_tracker

        import dask

        # the multiprocessing resource tracker is started by the first worker process: the last local
        # cluster of this process to close stops it, if none was running before the first started
        tracker = getattr(resource_tracker, "_resource_tracker", None)
        if not _LIVE and tracker is not None:
            _STATE["stop_tracker"] = getattr(tracker, "_pid", None) is None

        with dask.config.set({"distributed.worker.daemon": False, "logging.distributed": "error"}):
            self.cluster = distributed.LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                # no dashboard; the scheduler's HTTP routes (health) on a free loopback port, not 8787
                scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
                scheduler_port=0,
                silence_logs=50,
            )
        _LIVE.add(id(self))
        try:
            self.client = distributed.Client(self.cluster)
        except BaseException:
            self.close()
            raise

    # -- evaluation ----------------------------------------------------------------
    def map(self, fn: Callable, problem, xs: Sequence) -> list[dict]:
        """``fn(problem, x)`` for every x, records in the order of ``xs`` (cached ones reused)."""
        keys = [key_of(x) for x in xs]
        todo: dict[tuple, int] = {}
        for i, k in enumerate(keys):
            if k not in self.cache and k not in todo:
                todo[k] = i
        bar = self._bar(len(todo))
        t0 = time.perf_counter()
        try:
            if todo and self.client is None:
                for k, i in todo.items():
                    self._store(k, xs[i], fn(problem, xs[i]), bar)
            elif todo:
                from distributed import as_completed

                assert self.client is not None
                items = list(todo.items())
                # chunks of several designs per task (about 4 tasks per worker): the scheduler's cost per
                # task is shared by the chunk, and the workers stay balanced
                size = max(1, min(CHUNK_MAX, len(items) // (4 * max(1, self.workers))))
                chunks = [items[a : a + size] for a in range(0, len(items), size)]
                futs = {
                    self.client.submit(_run_chunk, fn, problem, [list(xs[i]) for _, i in c], pure=False): c
                    for c in chunks
                }
                for fut in as_completed(list(futs)):
                    for (k, i), rec in zip(futs[fut], fut.result(), strict=True):
                        self._store(k, xs[i], rec, bar)
        finally:
            if bar is not None:
                bar.close()
        self.seconds += time.perf_counter() - t0
        for k in keys:
            if k not in self._ordered:
                self._ordered.add(k)
                self.order.append(k)
        return [self.cache[k] for k in keys]

    def _store(self, k, x, rec: dict, bar) -> None:
        self.cache[k] = rec
        self.evaluated += 1
        if self.on_record is not None:
            self.on_record(x, rec)
        if bar is not None:
            bar.update(1)

    def _bar(self, total: int):
        if not (self.progress and total and getattr(sys.stderr, "isatty", lambda: False)()):
            return None
        from pkm.util.progress import _Bar

        return _Bar(total=total, file=sys.stderr, unit="design", desc="designs", leave=False, dynamic_ncols=True)

    def preload(self, x, rec: dict) -> None:
        """Put a record of an earlier (interrupted) run in the cache."""
        self.cache[key_of(x)] = rec

    # -- lifetime --------------------------------------------------------------------
    def close(self) -> None:
        """Close the client, and the local cluster with its worker processes (idempotent)."""
        import logging

        client, cluster = self.client, self.cluster
        self.client = self.cluster = None
        log = logging.getLogger("distributed")
        level = log.level
        log.setLevel(logging.ERROR)  # closing is routine: no INFO lines (another cluster may have reset them)
        try:
            if client is not None:
                client.close()
        finally:
            try:
                if cluster is not None:
                    cluster.close()
            finally:
                if cluster is not None:
                    _LIVE.discard(id(self))
                    if not _LIVE and _STATE.pop("stop_tracker", False):
                        from multiprocessing import resource_tracker

                        tracker = getattr(resource_tracker, "_resource_tracker", None)
                        if hasattr(tracker, "_stop"):
                            tracker._stop()  # type: ignore[union-attr]  # its process would outlive the run
                log.setLevel(level)

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
