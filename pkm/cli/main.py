"""Command-line interface: ``pkm-kinematics <command>``.

Angles are given and printed in degrees, lengths in m. Whatever goes wrong, the
command prints one line and no traceback:

- bad input (a :class:`~pkm.errors.PkmError`, or bad options): ``pkm-kinematics:
  error: ...`` on stderr, exit status 2; with ``--json`` the same as one JSON object
  ``{"error": message, "type": class name}`` on stdout;
- a system error (disk full, permissions, a name too long, out of memory): one line, status 2;
- Ctrl-C (SIGINT): ``pkm-kinematics: error: interrupted ...`` and status 130; SIGTERM: status
  143; SIGHUP: status 129 (128 + the signal's number, as a shell reports a process killed by
  it). Writing commands leave nothing half-written: they write all or nothing, and undo
  their moves before exiting;
- anything else (a bug): ``pkm-kinematics: internal error: ...`` with a hint to report it, status 1.

The convention, documented in docs/cli.md: 0 success, 1 internal error only, 2 every user or
system error, 128 + N ended by signal N (130, 143, 129).

Warnings of the package (:class:`~pkm.errors.PkmWarning`, e.g. idle motions) are printed as one line
``pkm-kinematics: warning: ...`` on stderr, without Python's file and source line.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import threading
import warnings

from pkm.cli import analyze, export, jacobian, plan, reproduce, synthesize
from pkm.cli.common import Parser, UsageError, short, version
from pkm.errors import PkmError, PkmWarning
from pkm.util import interrupts
from pkm.util.interrupts import Interrupted, interrupt

__all__ = ["EXIT_ERROR", "EXIT_INTERNAL", "Interrupted", "build_parser", "main"]

#: exit status of every user or system error
EXIT_ERROR = 2
#: exit status of an internal error (a bug of pkm-kinematics)
EXIT_INTERNAL = 1
#: signals handled like Ctrl-C (clean up, then exit with 128 + the signal's number)
_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))


#: the CLI's handler of SIGINT, SIGTERM and SIGHUP (records the signal, then raises)
_raise_interrupted = interrupt


@contextlib.contextmanager
def _signals_as_interrupts():
    """SIGINT/SIGTERM/SIGHUP raise KeyboardInterrupt / :class:`Interrupted` while the command
    runs (main thread only; a signal ignored when the command starts, as under ``nohup``, stays
    ignored), and are recorded (:mod:`pkm.util.interrupts`): a write still stops
    before its commit when Python swallowed the exception (raised in a weakref callback)."""
    old = {}
    interrupts.clear()
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, *_SIGNALS):
            try:
                now = signal.getsignal(s)
                if now is signal.SIG_IGN or (s == signal.SIGINT and now is not signal.default_int_handler):
                    continue  # ignored (nohup, a background job) or the caller's own: left as it is
                old[s] = signal.signal(s, _raise_interrupted)
            except (OSError, ValueError, TypeError):
                pass
    try:
        yield
    finally:
        for s, h in old.items():
            with contextlib.suppress(OSError, ValueError, TypeError):
                signal.signal(s, h)
        interrupts.clear()


#: built-in subcommand modules, each with ``register(sub)``
COMMANDS = (jacobian, reproduce, plan, export, analyze, synthesize)

_REPORT = "please report it with the command line at https://github.com/pkm-kinematics/pkm-kinematics/issues"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests).

    Its ``error`` raises :class:`pkm.cli.common.UsageError` (a PkmError) instead of exiting.
    """
    p = Parser(
        prog="pkm-kinematics",
        description="Kinematic design of the 2-PRR Orthoglide with a translational table "
        "(Moreno & Pamanes, 2011) on Pinocchio. Angles in deg, lengths in m. "
        "Example: pkm-kinematics jacobian --case 3",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {version()}", help="print the version and exit")
    sub = p.add_subparsers(dest="command", parser_class=Parser, required=True, metavar="COMMAND")
    for mod in COMMANDS:
        mod.register(sub)
    _plugins(sub)
    return p


def _plugins(sub) -> None:
    """Subcommands registered by other packages (entry points ``pkm_kinematics.commands``;
    ``viz`` registers ``view``). pkm itself imports no viewer. A plugin that fails to
    load is skipped (its command then does not exist)."""
    from importlib.metadata import entry_points

    for ep in entry_points(group="pkm_kinematics.commands"):
        try:
            register = ep.load()
            register(sub)
        except Exception:  # noqa: BLE001 - a broken plugin must not break the built-in commands
            continue


def _report(as_json: bool, message: str, kind: str, prefix: str = "error") -> None:
    message = " ".join(str(message).split()) or kind  # one line
    message = short(message, 2000)
    if as_json:
        print(json.dumps({"error": message, "type": kind}), flush=True)
    else:
        print(f"pkm-kinematics: {prefix}: {message}", file=sys.stderr, flush=True)


def _show_warning(message, category, filename, lineno, file=None, line=None, _default=warnings.showwarning):
    """``warnings.showwarning`` of the CLI: a PkmWarning as one line, others as Python shows them."""
    if not issubclass(category, PkmWarning):
        _default(message, category, filename, lineno, file, line)
        return
    text = short(" ".join(str(message).split()), 2000)
    try:
        print(f"pkm-kinematics: warning: {text}", file=sys.stderr if file is None else file, flush=True)
    except (OSError, ValueError):
        pass


def main(argv=None) -> int:
    """Entry point of ``pkm-kinematics``; returns the exit status: 0, 2 (user or system
    error), 130/143/129 (SIGINT/SIGTERM/SIGHUP), 1 (internal error)."""
    with warnings.catch_warnings(), _signals_as_interrupts():
        warnings.showwarning = _show_warning
        try:
            return _main(argv)
        except KeyboardInterrupt as exc:  # a second signal while the first was reported
            return 128 + getattr(exc, "signum", signal.SIGINT)


def _main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    as_json = "--json" in argv
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        as_json = bool(getattr(args, "json", False))
        return int(args.func(args) or 0)
    except UsageError as exc:
        _report(as_json, str(exc), "UsageError")
        return EXIT_ERROR
    except PkmError as exc:
        _report(as_json, str(exc), type(exc).__name__)
        return EXIT_ERROR
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        name = "interrupted" if signum == signal.SIGINT else f"ended by {signal.Signals(signum).name}"
        _report(as_json, f"{name} (nothing was written)", "KeyboardInterrupt", "error")
        return 128 + signum
    except BrokenPipeError:
        try:  # stdout's reader went away: stay quiet, also at interpreter exit
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 0
    except MemoryError:
        _report(as_json, "out of memory (the inputs ask for too much; use smaller ones)", "MemoryError")
        return EXIT_ERROR
    except OSError as exc:
        where = f" '{short(exc.filename, 200)}'" if getattr(exc, "filename", None) else ""
        _report(as_json, f"system error{where}: {exc.strerror or exc}", type(exc).__name__)
        return EXIT_ERROR
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except Exception as exc:  # noqa: BLE001 - never a traceback
        _report(as_json, f"{type(exc).__name__}: {short(str(exc), 300)} ({_REPORT})", "InternalError", "internal error")
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
