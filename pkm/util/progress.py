"""A minimal terminal progress bar (stderr), no dependency."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Progress over ``total`` steps: a redrawn bar on a terminal, one line per step otherwise.

    Args:
        total: Number of steps.
        stream: Where to draw (default stderr).
        enabled: False to draw nothing.
    """

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total, self.done = total, 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()

    def step(self, label: str) -> None:
        """Mark one step done, showing ``label``."""
        self.done += 1
        if not self.enabled:
            return
        n = 30
        k = int(n * self.done / self.total)
        line = f"[{'#' * k}{'.' * (n - k)}] {self.done}/{self.total} {time.perf_counter() - self.t0:5.1f} s  {label}"
        if self.tty:
            self.stream.write("\r" + line[:100].ljust(100))
            if self.done == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
