"""Signals received while a command runs, kept until the command acts on them.

The CLI's handler (SIGINT, SIGTERM, SIGHUP) raises an exception in the main thread so
that every ``finally`` and staging rollback runs. Python swallows an exception raised
while a weakref callback or a ``__del__`` runs (it prints "Exception ignored in ...",
e.g. inside the import system's module locks): the command would then go on and write
its outputs after Ctrl-C. So the handler also records the signal, and a write checks
the record before its commit (:func:`raise_if_pending`, called by
:func:`pkm.util.staging.staged_output`).
"""

from __future__ import annotations

import signal

__all__ = ["Interrupted", "clear", "interrupt", "pending", "raise_if_pending"]

_received: list[int] = []  # signal numbers received and not acted on, oldest first


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP received: raised in the main thread like Ctrl-C, so every
    ``finally`` and staging rollback runs (attribute ``signum``)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _exception(signum: int) -> KeyboardInterrupt:
    return KeyboardInterrupt() if signum == signal.SIGINT else Interrupted(signum)


def interrupt(signum: int, frame=None) -> None:
    """A signal handler: record ``signum``, then raise KeyboardInterrupt (SIGINT) or
    :class:`Interrupted` (other signals)."""
    _received.append(int(signum))
    raise _exception(signum)


def pending() -> int | None:
    """The first signal recorded and not cleared (None: none)."""
    return _received[0] if _received else None


def clear() -> None:
    """Forget the signals recorded (a command starts or ends)."""
    _received.clear()


def raise_if_pending() -> None:
    """Raise the exception of a signal recorded earlier whose exception Python swallowed
    (nothing if none was recorded)."""
    s = pending()
    if s is not None:
        raise _exception(s)
