"""Drawing the reproduction's figures beside its computations, in forked worker processes.

:class:`FigureDrawer` stands for the :mod:`pkm.reproduction.figures` module: a call
``drawer.plot_x(..., path)`` hands the figure to a worker process (forked from this
one, so it shares the imported Matplotlib and the patched state, and draws exactly
what this process would) and returns at once; leaving the ``with`` block waits for
every figure and raises the first error. Where processes cannot be forked (no
``fork`` start method, or the arguments do not pickle), figures are drawn here, in
order. The files are the same either way.
"""

from __future__ import annotations

import multiprocessing
import pickle
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

__all__ = ["WORKERS", "FigureDrawer"]

#: Worker processes (the development machine has 2 cores).
WORKERS = 2


def _draw(name: str, args: tuple, kwargs: dict):
    from pkm.reproduction import figures

    return getattr(figures, name)(*args, **kwargs)


class FigureDrawer:
    """Context manager drawing ``figures.plot_*`` calls in worker processes.

    Args:
        figures: The figures module (its functions are looked up by name).
        workers: Worker processes; 0 draws in this process; default :data:`WORKERS`.
    """

    def __init__(self, figures, workers: int | None = None):
        self._figures = figures
        workers = WORKERS if workers is None else workers
        self._workers = workers if "fork" in multiprocessing.get_all_start_methods() else 0
        self._pool: ProcessPoolExecutor | None = None
        self._futures: list = []

    def __enter__(self) -> FigureDrawer:
        return self

    def __getattr__(self, name: str):
        fn = getattr(self._figures, name)
        if not name.startswith("plot_") or not self._workers:
            return fn

        def submit(*args, **kwargs):
            try:
                pickle.dumps((args, kwargs))
            except (pickle.PicklingError, TypeError, AttributeError):
                return fn(*args, **kwargs)
            try:
                if self._pool is None:
                    self._figures._plt()  # import Matplotlib once, here: the workers inherit it
                    with warnings.catch_warnings():  # Python >= 3.12 warns about forking with threads
                        warnings.simplefilter("ignore", DeprecationWarning)
                        ctx = multiprocessing.get_context("fork")
                        self._pool = ProcessPoolExecutor(self._workers, mp_context=ctx)
                        future = self._pool.submit(_draw, name, args, kwargs)  # forks the workers
                else:
                    future = self._pool.submit(_draw, name, args, kwargs)
            except (OSError, BrokenProcessPool):  # no process to be had: draw here
                self._workers = 0
                return fn(*args, **kwargs)
            self._futures.append((future, fn, args, kwargs))
            return None

        return submit

    def wait(self) -> None:
        """Wait for every figure handed out; raise the first error of a worker. Figures
        whose worker died (out of memory, killed) are drawn here."""
        for future, fn, args, kwargs in self._futures:
            try:
                future.result()
            except BrokenProcessPool:
                fn(*args, **kwargs)

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                self.wait()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
