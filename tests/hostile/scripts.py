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


def ctrl_c_reproduce(W: Path) -> None:
    (W / "o").mkdir()
    (W / "o" / "notes.txt").write_text("mine")
    before = tree(W)
    p = _cli("reproduce", "--out", W / "o")
    time.sleep(2.5)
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


def _stopped_at(args, k: int) -> subprocess.Popen:
    """Run the CLI with the staging hook stopping it (SIGSTOP) before the k-th rename of its commit;
    return once it is stopped (AssertionError if it ended first)."""
    env = dict(os.environ, MPLBACKEND="Agg", PKM_TEST_COMMIT_STOP=str(k))
    p = subprocess.Popen(
        [sys.executable, "-m", "pkm.cli", *map(str, args)],
        cwd=ROOT,
        env=env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    end = time.monotonic() + 60
    while time.monotonic() < end:
        try:
            state = Path(f"/proc/{p.pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            state = "gone"
        if state == "T":
            return p
        if p.poll() is not None:
            raise AssertionError(f"ended before rename {k}: {p.communicate()[1][-300:]!r}")
        time.sleep(0.02)
    p.kill()
    p.communicate()
    raise AssertionError(f"never reached rename {k}")


def killed_commits(W: Path) -> None:
    """`urdf` into a folder of an earlier run, ended by SIGTERM/SIGHUP/SIGKILL before renames 1..last:
    the earlier outputs exactly (SIGKILL: after the next run's recovery), never a mix; a URDF never
    loads beside a sidecar of the other run; the re-run needs no --force."""
    import shutil

    out = W / "o"
    p = _cli("urdf", "--gamma1", "50", "--out", out)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err[-300:]
    old = tree(out)
    last = 1 + 2 * len(old) + 1  # the journal, two renames per file (its manifest too), the journal's removal
    runs = []
    for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGKILL):
        for k in (1, 2, 5, last):
            d = W / f"{sig.name}-{k}"
            shutil.copytree(out, d)
            runs.append((sig, k, d, _stopped_at(["urdf", "--gamma1", "60", "--out", d], k)))
    try:
        for sig, k, d, p in runs:
            _check_killed(sig, k, d, p, old)
    finally:
        for *_, p in runs:
            if p.poll() is None:
                p.kill()
                p.communicate()


def _check_killed(sig, k, d, p, old) -> None:
    import pkm

    if True:
        os.kill(p.pid, sig)
        os.kill(p.pid, signal.SIGCONT)
        _, err = p.communicate(timeout=60)
        where = f"{sig.name} before rename {k}"
        if sig == signal.SIGKILL:
            assert p.returncode == -9, where
            if (d / ".pkm-commit.json").exists():  # mid-commit: readers refuse until a run recovers
                try:
                    pkm.load(d / "assisted_pkm.urdf")
                except pkm.PkmError as exc:
                    assert "interrupted" in str(exc), f"{where}: {exc}"
                else:
                    raise AssertionError(f"{where}: a URDF loaded from a folder in mid-commit")
            else:  # before the journal: the earlier outputs, and a staging folder the next run removes
                seen = {n: h for n, h in tree(d).items() if not n.startswith(".partial-")}
                assert seen == old, f"{where}: outputs changed without a journal"
        else:
            assert p.returncode == 128 + sig, f"{where}: status {p.returncode}: {err[-300:]!r}"
            _one_line(err)
            assert tree(d) == old, f"{where}: the folder is not its earlier state"
        r = _cli("urdf", "--gamma1", "60", "--out", d)
        _, err = r.communicate(timeout=60)
        assert r.returncode == 0, f"{where}: re-run refused: {err[-300:]!r}"
        new = tree(d)
        assert set(new) == set(old) and new != old, f"{where}: after the re-run {sorted(set(new) ^ set(old))}"
        assert (
            "60" in (d / "assisted_pkm.closures.yaml").read_text()
            or new["assisted_pkm.urdf"] != old["assisted_pkm.urdf"]
        ), where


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
        time.sleep(2.5)
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
        assert p.returncode == 128 + sig, f"status {p.returncode} after {sig.name}: {err[-300:]!r}"
        last = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()][-1]
        assert last.startswith("pkm-kinematics: error: ") and "Traceback" not in err, err[-300:]
        assert tree(W) == before, f"{sig.name} left files: {sorted(set(tree(W)) - set(before))[:3]}"
