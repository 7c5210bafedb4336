"""Hostile scenarios that need processes of their own (signals, limits); each raises AssertionError
when mishandled. ``W`` is an empty work folder."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.hostile.child import tree
from tests.procs import alive as _alive
from tests.procs import children, listening

ROOT = Path(__file__).resolve().parents[2]


def _cli(*args, **kw) -> subprocess.Popen:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.Popen(
        [sys.executable, "-m", "pkm.cli", *map(str, args)],
        cwd=ROOT,
        env=env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        **kw,
    )


def _one_line(err: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, "traceback: " + err[-300:]
    assert len(lines) == 1 and lines[0].startswith("pkm-kinematics: "), f"not one line: {err[-300:]!r}"


def _mid_run(p: subprocess.Popen, out: Path, timeout: float = 60.0) -> None:
    """Wait until the command's staging folder in ``out`` holds a file (the run is computing,
    its commit not begun), rather than a fixed time a faster run may outlast."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if any(any(d.iterdir()) for d in out.glob(".partial-*") if d.is_dir()):
            return
        if p.poll() is not None:
            raise AssertionError(f"the run ended (status {p.returncode}) before writing into its staging folder")
        time.sleep(0.005)
    raise AssertionError(f"no file in a staging folder of {out} after {timeout:.0f} s")


def ctrl_c_reproduce(W: Path) -> None:
    (W / "o").mkdir()
    (W / "o" / "notes.txt").write_text("mine")
    before = tree(W)
    p = _cli("reproduce", "--out", W / "o")
    _mid_run(p, W / "o")
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, f"status {p.returncode} after Ctrl-C: {err[-300:]!r}"
    _one_line(err.replace("\r", "\n").splitlines()[-1] if err.strip() else err)
    assert tree(W) == before, f"Ctrl-C left files: {sorted(set(tree(W)) - set(before))[:3]}"


def _limited(code: str, limit: int) -> subprocess.CompletedProcess:
    pre = (
        "import resource, signal; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
        f"resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))\n"
    )
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-c", pre + code], cwd=ROOT, env=env, text=True, capture_output=True, timeout=120
    )


def full_disk_reproduce(W: Path) -> None:
    """Files larger than 20 kB cannot be written (EFBIG, as on a full disk)."""
    (W / "o").mkdir()
    (W / "o" / "notes.txt").write_text("mine")
    before = tree(W)
    r = _limited(
        "import sys; from pkm.cli.main import main; "
        f"sys.exit(main(['reproduce', '--quiet', '--out', {str(W / 'o')!r}]))",
        20_000,
    )
    assert r.returncode == 2, f"status {r.returncode}: {r.stderr[-300:]!r}"
    _one_line(r.stderr)
    assert tree(W) == before, "a write that failed left files"


def full_disk_urdf(W: Path) -> None:
    before = tree(W)
    r = _limited(
        f"import sys; from pkm.cli.main import main; sys.exit(main(['urdf', '--out', {str(W / 'o')!r}]))", 2_000
    )
    assert r.returncode == 2, f"status {r.returncode}: {r.stderr[-300:]!r}"
    _one_line(r.stderr)
    assert tree(W) == before, "a write that failed left files"


def failed_plan_keeps_summary(W: Path) -> None:
    (W / "ok.nc").write_text("G1 X5 Y0 F600\n")
    (W / "far.nc").write_text("G1 X5000 Y0 F600\n")
    p = _cli("plan", W / "ok.nc", "--strategy", "fixed", "--no-animation", "--out", W / "o")
    out, err = p.communicate(timeout=100)
    assert p.returncode == 0, f"a plan that should work failed: {err[-300:]!r}"
    before = tree(W)
    p = _cli("plan", W / "far.nc", "--strategy", "fixed", "--no-animation", "--out", W / "o")
    out, err = p.communicate(timeout=100)
    assert p.returncode == 2, f"status {p.returncode}: {err[-300:]!r}"
    _one_line(err)
    assert tree(W) == before, "a failing plan changed the folder (summary.json)"


def rerun_and_force(W: Path) -> None:
    """Own files are replaced on a re-run; a user's needs --force; the manifest is not a licence."""
    for _ in range(2):
        p = _cli("urdf", "--out", W / "o")
        _, err = p.communicate(timeout=60)
        assert p.returncode == 0, f"re-run refused: {err[-300:]!r}"
    (W / "o" / "package.xml").write_text("edited")
    before = tree(W)
    p = _cli("urdf", "--out", W / "o")
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "package.xml" in err, f"status {p.returncode}: {err[-300:]!r}"
    assert tree(W) == before
    p = _cli("urdf", "--out", W / "o", "--force")
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err[-300:]
    assert (W / "o" / "package.xml").read_text() != "edited"
    m = json.loads((W / "o" / ".pkm-outputs.json").read_text())["files"]
    assert m["package.xml"] == hashlib.sha256((W / "o" / "package.xml").read_bytes()).hexdigest()


def view_loopback_signals(W: Path) -> None:
    """The viewer listens on loopback only; SIGHUP and SIGKILL leave no server (tests/test_viz_server.py
    has every signal)."""
    loopback = {"0100007F", "00000000000000000000000001000000", "0000000000000000FFFF00000100007F"}
    for sig in (signal.SIGHUP, signal.SIGKILL):
        p = _cli("view", "--case", "1")
        try:
            line = p.stdout.readline()
            assert line.startswith("serving http://127.0.0.1:"), line + p.stderr.read()[-300:]
            kids = children(p.pid)
            assert kids, "no server process"
            addrs = [a for k in kids for a, _ in listening(k)]
            assert addrs and set(addrs) <= loopback, f"listening on {addrs}"
            p.send_signal(sig)
            p.wait(timeout=30)
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
            p.stdout.close()
            p.stderr.close()
        end = time.monotonic() + 10
        while any(_alive(k) for k in kids) and time.monotonic() < end:
            time.sleep(0.1)
        left = [k for k in kids if _alive(k)]
        for k in left:
            os.kill(k, signal.SIGKILL)
        assert not left, f"the MeshCat server outlived `view` ended by {signal.Signals(sig).name}"


def threads(W: Path) -> None:
    """8 threads, one robot: every Jacobian equals the one computed alone."""
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    import pkm

    robot = pkm.load("assisted_pkm")
    rng = np.random.default_rng(3)
    rhos = [np.array([rng.uniform(0.5, 1.1), rng.uniform(0.5, 1.1), rng.uniform(-0.5, 0.5)]) for _ in range(40)]
    ref = []
    for r in rhos:
        try:
            ref.append(robot.jacobian(robot.forward(r)))
        except pkm.PkmError:
            ref.append(None)

    def work(i):
        bad = 0
        for r, J in zip(rhos, ref, strict=True):
            try:
                got = robot.jacobian(robot.forward(r))
            except pkm.PkmError:
                got = None
            bad += (J is None) != (got is None) or (J is not None and not np.allclose(J, got, atol=1e-10))
        return bad

    with ThreadPoolExecutor(8) as ex:
        bad = sum(ex.map(work, range(16)))
    assert bad == 0, f"{bad} mismatches between threads"


def stale_leftovers(W: Path) -> None:
    """A staging folder of a killed run (with our marker, its process gone) is removed by the next
    run; a user's `.partial-x` folder is left alone."""
    out = W / "o"
    (out / ".partial-dead").mkdir(parents=True)
    (out / ".partial-dead" / ".pkm-staging").write_text("999999999")
    (out / ".partial-dead" / "assisted_pkm.urdf").write_text("half")
    (out / ".partial-users").mkdir()
    (out / ".partial-users" / "keep").write_text("mine")
    p = _cli("urdf", "--out", out)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err[-300:]
    assert not (out / ".partial-dead").exists(), "a stale staging folder of ours was left"
    assert (out / ".partial-users" / "keep").read_text() == "mine", "a user's folder was removed"


def sigterm_reproduce(W: Path) -> None:
    """SIGTERM and SIGHUP in the middle of `reproduce` (not at the commit): status 143/129, one line,
    nothing left."""
    (W / "o").mkdir()
    (W / "o" / "notes.txt").write_text("mine")
    before = tree(W)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        p = _cli("reproduce", "--out", W / "o")
        _mid_run(p, W / "o")
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
        assert p.returncode == 128 + sig, f"status {p.returncode} after {sig.name}: {err[-300:]!r}"
        last = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()][-1]
        assert last.startswith("pkm-kinematics: error: ") and "Traceback" not in err, err[-300:]
        assert tree(W) == before, f"{sig.name} left files: {sorted(set(tree(W)) - set(before))[:3]}"
