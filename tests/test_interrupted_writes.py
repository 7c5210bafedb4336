"""Writing commands killed in the middle of their commit (issue 21, item 2).

``PKM_TEST_COMMIT_STOP=k`` makes the command stop itself (SIGSTOP) before the k-th rename of
:func:`pkm.util.staging._commit`; the test then sends SIGTERM, SIGHUP or SIGKILL (and SIGCONT)
and checks the folder: the earlier outputs exactly (a new run's files never beside old ones),
no leftover after a handled signal, readers refusing a folder a SIGKILL left mid-commit, and a
re-run that succeeds without ``--force`` and leaves no ``.partial*``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import pkm
from pkm.errors import PkmError
from pkm.util.files import JOURNAL, read_text_bounded
from pkm.util.staging import recover

ROOT = Path(__file__).resolve().parents[1]


def _tree(d: Path) -> dict:
    out = {}
    for p in sorted(d.rglob("*")):
        out[str(p.relative_to(d))] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


def _run(args, stop: int | None = None) -> subprocess.Popen:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    if stop:
        env["PKM_TEST_COMMIT_STOP"] = str(stop)
    return subprocess.Popen(
        [sys.executable, "-m", "pkm.cli", *map(str, args)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_stopped(p: subprocess.Popen, timeout: float = 120.0) -> bool:
    """True once ``p`` stopped itself at the hook; False if it ended first."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        st = _state(p.pid)
        if st == "T":
            return True
        if p.poll() is not None:
            return False
        time.sleep(0.02)
    p.kill()
    raise AssertionError("the command neither stopped at the hook nor ended")


COMMANDS = {
    # (argv before --out, a design option whose two values give different files)
    "urdf": (["urdf"], ["--gamma1", "50"], ["--gamma1", "60"]),
    "reproduce": (["reproduce", "--quiet"], ["--gamma1", "50"], ["--gamma1", "60"]),
    "analyze": (
        ["analyze", "orthoglide_2dof", "--frame", "tool", "--quiet", "--grid", "9"],
        ["--bounds", "rho1", "0.5", "1.0"],
        ["--bounds", "rho1", "0.6", "1.0"],
    ),
}


def _ok(p: subprocess.Popen) -> None:
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err[-400:]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_killed_commit_leaves_old_outputs_or_new(tmp_path, command):
    base, old_opt, new_opt = COMMANDS[command]
    out = tmp_path / "o"
    _ok(_run([*base, *old_opt, "--out", out]))
    (out / "notes.txt").write_text("the user's")
    old = _tree(out)
    _ok(_run([*base, *new_opt, "--out", tmp_path / "n"]))
    new = _tree(tmp_path / "n")
    new["notes.txt"] = old["notes.txt"]
    assert new != old
    # rename points: 1 = the journal, then two per replaced file, the last = the journal's removal
    last = 1 + 2 * sum(1 for k in old if k != "notes.txt") + 1
    plan = {
        signal.SIGTERM: (1, last // 2),
        signal.SIGHUP: (2, last),
        signal.SIGKILL: (3, last // 2 + 1, last),
    }
    if command != "urdf":  # the slow commands: each signal at one point, the three points apart
        plan = {signal.SIGTERM: (1,), signal.SIGHUP: (last // 2,), signal.SIGKILL: (last // 2 + 1,)}
    runs = []  # one copy of the folder per (signal, point), run side by side
    for sig, points in plan.items():
        for k in points:
            d = tmp_path / f"{signal.Signals(sig).name}-{k}"
            shutil.copytree(out, d)
            runs.append((sig, k, d, _run([*base, *new_opt, "--out", d], stop=k)))
    for sig, k, _d, p in runs:
        where = f"{command}, {signal.Signals(sig).name} before rename {k}"
        assert _wait_stopped(p), f"{where}: never reached: {p.communicate()[1][-300:]}"
        os.kill(p.pid, sig)
        os.kill(p.pid, signal.SIGCONT)
    for sig, k, d, p in runs:
        where = f"{command}, {signal.Signals(sig).name} before rename {k}"
        _, err = p.communicate(timeout=60)
        if sig == signal.SIGKILL:
            assert p.returncode == -9
            assert (d / JOURNAL).exists(), where
            # a reader refuses every file the unfinished commit names, until a run recovers
            for name in old:
                if name != "notes.txt" and (d / name).exists():
                    with pytest.raises(PkmError, match="interrupted"):
                        read_text_bounded(d / name, 1 << 26, "file")
            recover(d)
        else:
            assert p.returncode == 128 + sig, f"{where}: status {p.returncode}: {err[-300:]}"
            assert "Traceback" not in err and err.strip().startswith("pkm-kinematics: "), err[-300:]
        assert _tree(d) == old, f"{where}: the folder is not its earlier state"
    # re-runs succeed without --force and leave the new outputs, nothing else
    for d in (runs[0][2], runs[-1][2]):
        _ok(_run([*base, *new_opt, "--out", d]))
        _assert_new(d, new, old)


#: outputs that hold run times (they differ from run to run)
VOLATILE = {"analysis.json", "report.json", "report.md", ".pkm-outputs.json"}


def _assert_new(d: Path, new: dict, old: dict) -> None:
    """``d`` holds the new outputs, complete: the same names, the same bytes (outputs with run
    times: the manifest's hashes), none of the old run's changed files."""
    got = _tree(d)
    assert set(got) == set(new), f"{d.name}: files {sorted(set(got) ^ set(new))}"
    manifest = json.loads((d / ".pkm-outputs.json").read_text())["files"]
    for name, h in got.items():
        if name in VOLATILE:
            assert name == ".pkm-outputs.json" or manifest[name] == h, f"{d.name}: {name} is not the manifest's"
        else:
            assert h == new[name], f"{d.name}: {name} is not the new run's"
    assert any(got[n] != old.get(n) for n in got if n not in VOLATILE), f"{d.name}: still the old outputs"


def test_sigkill_leftovers_are_recognised(tmp_path):
    """A re-run after SIGKILL rolls back and cleans up by itself (no recover() call first)."""
    out = tmp_path / "o"
    _ok(_run(["urdf", "--gamma1", "50", "--out", out]))
    old = _tree(out)
    p = _run(["urdf", "--gamma1", "60", "--out", out], stop=4)
    assert _wait_stopped(p)
    os.kill(p.pid, signal.SIGKILL)
    p.communicate(timeout=60)
    assert (out / JOURNAL).exists() and any(n.startswith(".partial-") for n in os.listdir(out))
    with pytest.raises(PkmError, match="interrupted"):
        pkm.load(out / "assisted_pkm.urdf")
    _ok(_run(["urdf", "--gamma1", "50", "--out", out]))
    assert _tree(out) == old
    assert pkm.load(out / "assisted_pkm.urdf").actuated == ("rho1", "rho2", "rho3")


def test_foreign_partial_folder_is_left_alone(tmp_path):
    out = tmp_path / "o"
    (out / ".partial-mine").mkdir(parents=True)
    (out / ".partial-mine" / "x").write_text("user's")
    _ok(_run(["urdf", "--out", out]))
    assert (out / ".partial-mine" / "x").read_text() == "user's"
