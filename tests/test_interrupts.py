"""pkm.util.interrupts: signals recorded until a write acts on them."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pkm.util import interrupts
from pkm.util.interrupts import Interrupted

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _clean():
    interrupts.clear()
    yield
    interrupts.clear()


@pytest.mark.parametrize(("signum", "kind"), [(signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, Interrupted)])
def test_the_handler_records_and_raises(signum, kind):
    with pytest.raises(kind) as info:
        interrupts.interrupt(signum)
    assert getattr(info.value, "signum", signal.SIGINT) == signum
    assert interrupts.pending() == signum
    with pytest.raises(kind):  # the record outlives the exception: a swallowed one is raised again
        interrupts.raise_if_pending()
    interrupts.clear()
    assert interrupts.pending() is None
    interrupts.raise_if_pending()  # nothing recorded: nothing raised


def test_a_recorded_signal_stops_a_write_before_its_commit(tmp_path):
    from pkm.util.staging import staged_output

    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("mine")
    with pytest.raises(Interrupted):
        with staged_output(out, ["a.txt"]) as stage:
            (stage / "a.txt").write_text("new")
            try:  # what Python does in a weakref callback: the handler's exception is swallowed
                interrupts.interrupt(signal.SIGTERM)
            except Interrupted:
                pass
    assert sorted(p.name for p in out.iterdir()) == ["mine.txt"]


_SWALLOWED = textwrap.dedent(
    """
    import signal, sys
    import importlib; m = importlib.import_module("pkm.cli.main")
    from pkm.util import staging

    real = staging._new_stage

    class Gone:  # its __del__ runs the CLI's handler: Python prints "Exception ignored" and goes on
        def __del__(self):
            m._raise_interrupted(signal.SIGTERM, None)

    def made(*a):
        d = real(*a)
        Gone()
        return d

    staging._new_stage = made
    sys.exit(m.main(["urdf", "--out", sys.argv[1]]))
    """
)


def test_a_signal_swallowed_by_python_still_stops_the_command(tmp_path):
    """SIGTERM whose exception Python swallowed (it came while a ``__del__`` or a weakref
    callback ran; the hostile Ctrl-C case of ``reproduce`` once hit one in the import system's
    module locks, and the command went on and wrote its files with status 0): the write stops
    before its commit, status 143, nothing written."""
    out = tmp_path / "o"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    p = subprocess.run(
        [sys.executable, "-c", _SWALLOWED, str(out)],
        cwd=ROOT,
        env=dict(os.environ, MPLBACKEND="Agg"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "Exception ignored" in p.stderr, p.stderr[-500:]  # the case is the one it means to be
    assert p.returncode == 143, (p.returncode, p.stderr[-500:])
    assert p.stderr.strip().splitlines()[-1].startswith("pkm-kinematics: error: ended by SIGTERM")
    assert sorted(q.name for q in out.iterdir()) == ["notes.txt"]


def _handlers_in_child(pre: str) -> str:
    code = pre + textwrap.dedent(
        """
        import signal
        import importlib; m = importlib.import_module("pkm.cli.main")
        seen = {}
        def cmd(args):
            seen.update({s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGHUP, signal.SIGTERM)})
        from pkm.cli import jacobian
        jacobian._cmd_jacobian = cmd
        m.main(["jacobian", "--case", "1"])
        print(*[("ours" if h is m._raise_interrupted else str(h)) for h in seen.values()])
        """
    )
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr[-500:]
    return p.stdout.strip()


def test_ignored_signals_stay_ignored():
    """Under nohup (SIGHUP ignored) or as a background job (SIGINT ignored) the command keeps
    them ignored; otherwise the three are handled by the CLI while it runs."""
    assert _handlers_in_child("") == "ours ours ours"
    ign = "import signal; signal.signal(signal.SIGHUP, signal.SIG_IGN); signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
    assert _handlers_in_child(ign) == f"{signal.SIG_IGN} {signal.SIG_IGN} ours"
