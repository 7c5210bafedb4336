"""The build of the C module pkm.core._native (setup.py) and the check that a module built
from another version of its source is not used (pkm.core.native.stale_reason).

These tests need no C compiler: setup.py is run with ``setuptools.setup`` captured, and the
import-time check is run in a child process on a copy of the package whose ``_native`` is a
stand-in (a Python module with a SOURCE_SHA256) or, where this checkout has one, the built
module.
"""

from __future__ import annotations

import hashlib
import json
import os
import runpy
import shutil
import subprocess
import sys
import types
from pathlib import Path

import pytest

import pkm.core.native as native

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "pkm" / "core" / "_native.c"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_setup_py_declares_the_optional_extension_with_its_source_hash(monkeypatch):
    """setup.py declares pkm.core._native from pkm/core/_native.c, optional (an install
    without a C compiler goes on), with the macro PKM_NATIVE_SOURCE_SHA256 the C string of
    the source's sha256; pyproject.toml declares no extension (setuptools calls
    [tool.setuptools] ext-modules experimental and warns)."""
    import setuptools

    tomllib = pytest.importorskip("tomllib")
    captured: dict = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kw: captured.update(kw))
    monkeypatch.chdir(ROOT)
    runpy.run_path(str(ROOT / "setup.py"), run_name="__main__")
    assert set(captured) == {"ext_modules"}  # everything else is in pyproject.toml
    (ext,) = captured["ext_modules"]
    assert ext.name == "pkm.core._native" and ext.sources == ["pkm/core/_native.c"] and ext.optional is True
    assert ("PKM_NATIVE_SOURCE_SHA256", f'"{_sha256(SOURCE)}"') in ext.define_macros
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    assert "ext-modules" not in tool and "ext_modules" not in tool


def test_stale_reason(tmp_path):
    """None for a module built from the source (the same sha256) or with no source to
    compare (a wheel install); a reason naming the module, the source and the command to
    run for a module of another source or without a hash."""
    source = tmp_path / "_native.c"
    source.write_bytes(b"/* version 1 */\n")
    module = types.ModuleType("pkm.core._native")
    module.__file__ = str(tmp_path / "_native.so")
    module.SOURCE_SHA256 = hashlib.sha256(b"/* version 1 */\n").hexdigest()
    assert native.stale_reason(module, source) is None
    assert native.stale_reason(module, tmp_path / "absent.c") is None
    source.write_bytes(b"/* version 2 */\n")
    reason = native.stale_reason(module, source)
    assert reason is not None
    assert "another version" in reason and str(source) in reason and module.__file__ in reason
    assert "pip install -e ." in reason
    del module.SOURCE_SHA256
    reason = native.stale_reason(module, source)
    assert reason is not None and "no sha256" in reason and "pip install -e ." in reason
    module.SOURCE_SHA256 = None  # not a string: no hash either
    assert native.stale_reason(module, source) is not None


_CHILD = r"""
import importlib, json, os, sys
from pathlib import Path
import pkm.core.native as native

src = Path(native.__file__).with_name("_native.c")
assert str(src).startswith(sys.argv[1]), src  # the copy, not the checkout
out = {"fresh": [native.AVAILABLE, native.UNAVAILABLE_REASON]}
text = src.read_bytes()
src.unlink()  # a wheel install without the source: nothing to compare
importlib.reload(native)
out["no source"] = [native.AVAILABLE, native.UNAVAILABLE_REASON]
src.write_bytes(text + b"\n/* edited after the build */\n")
importlib.reload(native)
out["edited"] = [native.AVAILABLE, native.UNAVAILABLE_REASON]
if sys.argv[2] == "built":  # the stale module is not used: the inverse problem has no C lane
    import pkm, pkm.core.inverse as inv
    fb = pkm.load("fivebar")
    prob = inv._problem(fb, inv.resolve_task(fb, None, None, None))
    out["lane"] = native.build_lane(prob, prob.fast_ops(fb.buffers())) is not None
    fb.inverse(fb.task_coordinates(fb.home) + [0.01, 0.02])
    out["solve lane"] = prob._native is not None
for flag in ("1", "0"):  # tests/test_native.py: an error under PKM_REQUIRE_NATIVE=1, else a skip
    os.environ["PKM_REQUIRE_NATIVE"] = flag
    try:
        importlib.import_module("tests.test_native")
        out["require " + flag] = "imported"
    except BaseException as e:
        out["require " + flag] = [type(e).__name__, str(e)]
print(json.dumps(out))
"""


def _stand_in(digest: str) -> str:
    return f"SOURCE_SHA256 = {digest!r}\nPLAN_VERSION = 2\n"


@pytest.mark.parametrize("kind", ["stand-in", "built"])
def test_a_module_of_another_source_is_not_used(tmp_path, kind):
    """A copy of the package: its module is used while its source is the one it was built
    from or is absent (a wheel); once the source is edited, AVAILABLE is False with a
    reason that says to rerun the install, no lane is built from the module, and
    tests/test_native.py fails under PKM_REQUIRE_NATIVE=1 (skips otherwise) saying so."""
    built = Path(native.__file__).parent.glob("_native.*.so") if kind == "built" else []
    so = next(iter(built), None)
    if kind == "built":
        if so is None or not native.AVAILABLE:
            if os.environ.get("PKM_REQUIRE_NATIVE") == "1":
                raise RuntimeError(
                    f"pkm.core._native is not usable (PKM_REQUIRE_NATIVE=1): {native.UNAVAILABLE_REASON}"
                )
            pytest.skip(f"no usable built module in this checkout: {native.UNAVAILABLE_REASON}")
    copy = tmp_path / "tree"
    shutil.copytree(ROOT / "pkm", copy / "pkm", ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    shutil.copytree(ROOT / "urdf", copy / "urdf")
    if so is not None:
        shutil.copy2(so, copy / "pkm" / "core" / so.name)
    else:
        (copy / "pkm" / "core" / "_native.py").write_text(_stand_in(_sha256(SOURCE)))
    env = {**os.environ, "PYTHONPATH": f"{copy}{os.pathsep}{ROOT}", "PYTHONDONTWRITEBYTECODE": "1"}
    run = subprocess.run(
        [sys.executable, "-c", _CHILD, str(copy), kind],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout.splitlines()[-1])
    assert out["fresh"] == [True, None]
    assert out["no source"] == [True, None]
    available, reason = out["edited"]
    assert available is False
    assert "another version" in reason and "run the install command again" in reason
    if kind == "built":
        assert out["lane"] is False and out["solve lane"] is False
    name, message = out["require 1"]
    assert name == "RuntimeError" and "PKM_REQUIRE_NATIVE=1" in message and reason in message
    name, message = out["require 0"]
    assert name == "Skipped" and reason in message


def test_the_documented_gcc_command_builds_the_module_with_its_hash(tmp_path):
    """docs/community.md's command that rebuilds the module in place (run as written, in a
    copy of the source with .venv/bin/python this interpreter) builds a module that imports
    and carries the sha256 of the source."""
    import re

    if shutil.which("gcc") is None:
        if os.environ.get("PKM_REQUIRE_NATIVE") == "1":
            raise RuntimeError("gcc not found (PKM_REQUIRE_NATIVE=1)")
        pytest.skip("gcc not found: the documented command cannot run")
    text = (ROOT / "docs" / "community.md").read_text(encoding="utf-8")
    (script,) = re.findall(r"```bash\n(PY=\.venv/bin/python\ngcc .*?)```", text, flags=re.S)
    (tmp_path / "pkm" / "core").mkdir(parents=True)
    shutil.copy2(SOURCE, tmp_path / "pkm" / "core" / "_native.c")
    (tmp_path / ".venv" / "bin").mkdir(parents=True)
    (tmp_path / ".venv" / "bin" / "python").symlink_to(sys.executable)
    run = subprocess.run(["bash", "-euo", "pipefail", "-c", script], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0 and not run.stderr, run.stderr  # -Wall -Wextra: no warning either
    probe = "import importlib.util as u, sys; s = u.spec_from_file_location('pkm.core._native', sys.argv[1]); "
    probe += "m = u.module_from_spec(s); s.loader.exec_module(m); print(m.SOURCE_SHA256)"
    (built,) = (tmp_path / "pkm" / "core").glob("_native.*.so")
    out = subprocess.run([sys.executable, "-c", probe, str(built)], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == _sha256(SOURCE)
