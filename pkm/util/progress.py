"""Progress reporting on stderr for long jobs (a ``tqdm`` bar on a terminal, silent otherwise)."""

from __future__ import annotations

import sys
from typing import IO

from tqdm import tqdm

__all__ = ["Progress"]


class _Bar(tqdm):
    # no monitor thread: every bar is closed by its owner, and a thread left
    # behind would outlive the job (and pytest's thread checks)
    monitor_interval = 0


class Progress:
    """Progress over ``total`` steps, drawn with ``tqdm`` when it is wanted.

    The bar is drawn only when ``enabled`` and ``stream`` is a terminal; off a
    terminal (a pipe, a log file, a test) and with ``enabled=False`` nothing is
    written. The bar is finished (a newline) when the last step is done or on
    :meth:`close`; use it as a context manager to close it on errors too.

    Args:
        total: Number of steps (>= 0).
        stream: Where to draw (default ``sys.stderr``).
        enabled: False to draw nothing (``--quiet``).
        desc: Short text before the bar.

    Example:
        >>> with Progress(3, enabled=False) as bar:
        ...     for name in ("a", "b", "c"):
        ...         bar.step(name)
    """

    def __init__(self, total: int, stream: IO[str] | None = None, enabled: bool = True, desc: str | None = None):
        self.total, self.done = int(total), 0
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty()) if callable(isatty) else False
        self.enabled = bool(enabled) and self.tty
        self._bar = None
        if self.enabled:
            self._bar = _Bar(
                total=self.total,
                file=self.stream,
                desc=desc,
                leave=True,
                dynamic_ncols=True,
                mininterval=0.0,
                bar_format="{desc}{percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}] {postfix}",
            )

    def step(self, label: str = "", n: int = 1) -> None:
        """Mark ``n`` steps done, showing ``label`` (what was just finished)."""
        self.done += n
        if self._bar is None:
            return
        self._bar.set_postfix_str(label[:60], refresh=False)
        self._bar.update(n)
        if self.done >= self.total:
            self.close()

    def close(self) -> None:
        """Finish the bar (idempotent)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
