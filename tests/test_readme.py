"""Every code block of the README runs as written from the checkout.

Python blocks run in a child interpreter with the checkout as working directory (their paths,
e.g. ``examples/part.nc``, are relative to it), every warning shown (``-W default``): the only one
allowed is the documented PkmWarning of the CAM part (its Z words are ignored). The command block
runs each command, with ``.venv/bin/`` meaning this interpreter's bin folder, in a temporary folder
holding a link to ``examples/`` (so outputs such as ``plans/`` land there, not in the checkout). Not
run: the install line (``python3 -m venv`` / ``pip install``: it is this very environment), the test
command (it is this test run), the live ``view`` server (it runs until interrupted; its static export
is run) and the docs build (``mkdocs build --strict``: tests/test_docs.py runs it when the [docs]
extra is installed, .ci/run always).
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
BIN = Path(sys.executable).parent


def blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def commands() -> list[str]:
    """Every shell command of the README's bash blocks, comments stripped, ``&&`` chains split."""
    out = []
    for b in blocks("bash"):
        for line in b.splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip()
            out += [c.strip() for c in line.split("&&") if c.strip()]
    return out


def _skip_reason(cmd: str) -> str | None:
    if cmd.startswith("python3 -m venv") or re.search(r"\bpip install\b", cmd):
        return "install line: this environment is the installed one"
    if cmd == ".venv/bin/python -m pytest":
        return "the test command: it is this run"
    if re.fullmatch(r"\.venv/bin/pkm-kinematics view(?! .*--static).*", cmd):
        return "live MeshCat server: runs until interrupted (the --static export is run)"
    if cmd.startswith(".venv/bin/mkdocs"):
        return "docs build: tests/test_docs.py::test_mkdocs_build_strict runs it (with the [docs] extra)"
    return None


CMDS = [c for c in commands() if _skip_reason(c) is None]


def test_readme_has_the_blocks_this_test_runs():
    assert len(blocks("python")) >= 1
    # every fenced block is one this test runs: no other language, no unlabelled block
    fences = re.findall(r"^```(\S*)$", README, flags=re.M)
    assert fences[::2] and set(fences[::2]) <= {"bash", "python"} and set(fences[1::2]) == {""}, fences
    assert len(fences) == 2 * (len(blocks("bash")) + len(blocks("python")))
    cmds = commands()
    skipped = {c: _skip_reason(c) for c in cmds if _skip_reason(c)}
    # exactly the documented skips: install, test, live view, docs build
    assert sorted(set(skipped.values())) == sorted(
        {
            "install line: this environment is the installed one",
            "the test command: it is this run",
            "live MeshCat server: runs until interrupted (the --static export is run)",
            "docs build: tests/test_docs.py::test_mkdocs_build_strict runs it (with the [docs] extra)",
        }
    ), skipped
    assert len(CMDS) >= 9, CMDS
    assert all(c.startswith(".venv/bin/") for c in CMDS), CMDS


def _env() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    return env


#: warnings a README block may show: (category, part of the message)
DOCUMENTED_WARNINGS = [("PkmWarning", "Z word(s)")]  # parse_gcode of the CAM part: its Z moves are ignored


@pytest.mark.parametrize("code", blocks("python"), ids=lambda c: c.strip().splitlines()[0][:40])
def test_python_block_runs(code):
    r = subprocess.run(
        [sys.executable, "-W", "default", "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600, env=_env()
    )
    # the block prints J_op of case 2 and its kappa_op, which the paper gives as 1 (at rho = 0.75579 m, 5 digits)
    kappas = re.findall(r"\]\]\s+([0-9.eE+-]+)\s*$", r.stdout, flags=re.M)
    assert kappas and abs(float(kappas[0]) - 1.0) < 1e-6, r.stdout + r.stderr[-3000:]
    assert r.returncode == 0, r.stderr[-3000:]
    shown = re.findall(r"^\S.*?:\d+: (\w*Warning): (.*)$", r.stderr, flags=re.M)
    assert all(any(c == cat and m in msg for c, m in DOCUMENTED_WARNINGS) for cat, msg in shown), r.stderr[-3000:]
    # the plan's line: duration (s), peak rate (m/s) and acceleration (m/s^2) within the default limits
    m = re.search(r"^([0-9.]+) s, peak rate ([0-9.]+) m/s, peak acceleration ([0-9.]+) m/s\^2$", r.stdout, flags=re.M)
    if "plan(" in code:
        assert m, r.stdout
        assert float(m[1]) > 0 and float(m[2]) <= 2.0 and float(m[3]) <= 1.0, r.stdout


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("readme")
    (d / "examples").symlink_to(ROOT / "examples")
    return d


@pytest.mark.parametrize("cmd", CMDS)
def test_command_runs(cmd, workdir):
    argv = shlex.split(cmd)
    argv[0] = str(BIN / Path(argv[0]).name)
    r = subprocess.run(argv, cwd=workdir, capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 0, f"{cmd}\n{r.stderr[-3000:]}"
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    if "--out" in argv:
        out = workdir / argv[argv.index("--out") + 1]
        assert out.is_dir() and any(out.iterdir()), f"{cmd}: nothing written to {out}"
    if "--static" in argv:
        page = workdir / argv[argv.index("--static") + 1]
        assert page.stat().st_size > 100_000, page  # a self-contained MeshCat page (~0.9 MB)
    if argv[1] == "reproduce" and "--out" not in argv:
        report = workdir / "paper-results" / "report.md"
        assert report.is_file()
        # the main job run again into the same folder (a user's second run): it replaces its own files,
        # keeps the user's, and refuses to replace one of its own that the user changed
        (workdir / "paper-results" / "notes.txt").write_text("mine")
        again = subprocess.run(argv, cwd=workdir, capture_output=True, text=True, timeout=600, env=_env())
        assert again.returncode == 0, again.stderr[-3000:]
        assert (workdir / "paper-results" / "notes.txt").read_text() == "mine"
        report.write_text(report.read_text() + "my edit\n")
        refused = subprocess.run(argv, cwd=workdir, capture_output=True, text=True, timeout=600, env=_env())
        assert refused.returncode == 2 and "report.md" in refused.stderr and "--force" in refused.stderr
        assert report.read_text().endswith("my edit\n")
    if argv[1:3] == ["jacobian", "--case"] and argv[3] == "3":
        # case 3 of the paper (its eq. 21): J_op = [[-0.8660, 0.8660, 0], [-0.5, -0.5, -1]], kappa_op = 1
        assert "0.8660" in r.stdout and "-0.5000" in r.stdout, r.stdout
