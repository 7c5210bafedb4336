"""Packaging metadata says what the files are: the license text matches the declared license, the
typing marker ships, meshcat is pinned below 0.4, the notebooks extra carries no pytest plugin."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")

ROOT = Path(__file__).resolve().parents[1]
PY = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
PROJECT = PY["project"]


def test_license_file_is_the_declared_license():
    assert PROJECT["license"] == "BSD-3-Clause" and PROJECT["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("BSD 3-Clause License")
    # the three clauses and the disclaimer of the SPDX BSD-3-Clause text
    for clause in (
        "Redistributions of source code must retain",
        "Redistributions in binary form must reproduce",
        "Neither the name of the copyright holder",
        'PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS"',
    ):
        assert clause in text, clause


def test_typing_marker_ships():
    assert (ROOT / "pkm" / "py.typed").is_file()
    assert "py.typed" in PY["tool"]["setuptools"]["package-data"]["pkm"]
    assert "Typing :: Typed" in PROJECT["classifiers"]


def test_no_project_urls():
    assert "urls" not in PROJECT  # no network hosts


def _reqs(extra: str) -> dict[str, str]:
    out = {}
    for r in PROJECT["optional-dependencies"][extra]:
        name = re.match(r"[A-Za-z0-9_.-]+", r).group(0).lower()
        out[name] = r
    return out


@pytest.mark.parametrize("extra", ["viz", "notebooks", "test"])
def test_meshcat_pinned_below_0_4(extra):
    assert _reqs(extra)["meshcat"].replace(" ", "") == "meshcat>=0.3.2,<0.4"


def test_notebooks_extra_has_no_pytest_plugin():
    reqs = _reqs("notebooks")
    assert "nbmake" not in reqs and "pytest" not in reqs
    assert {"jupyter", "ipykernel", "meshcat"} <= set(reqs)


def test_test_extra_has_what_the_tests_import():
    reqs = set(_reqs("test"))
    # imported or run by tests/: nbformat + nbclient (notebooks), hypothesis, example-robot-data, yourdfpy,
    # build (wheel test), mujoco, meshcat + ipykernel (viewer, notebook kernel)
    assert {
        "pytest",
        "nbformat",
        "nbclient",
        "ipykernel",
        "hypothesis",
        "example-robot-data",
        "yourdfpy",
        "build",
        "mujoco",
        "meshcat",
    } <= reqs


def test_docs_extra_and_tool_config():
    docs = set(_reqs("docs"))
    assert {"mkdocs", "mkdocs-material", "mkdocstrings", "mkdocs-jupyter"} <= docs
    assert any(r.startswith("mkdocstrings[python]") for r in PROJECT["optional-dependencies"]["docs"])
    assert PY["tool"]["ruff"]["line-length"] == 120
    assert {"E", "F", "W", "I", "B", "UP"} <= set(PY["tool"]["ruff"]["lint"]["select"])
    assert PY["tool"]["mypy"]["files"] == ["pkm"]
    ignored = {m for o in PY["tool"]["mypy"]["overrides"] if o.get("ignore_missing_imports") for m in o["module"]}
    assert {"pinocchio", "meshcat"} <= ignored


def test_changelog_keeps_a_changelog():
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "## [Unreleased]" in text
    assert re.search(rf"^## \[{re.escape(PROJECT['version'])}\] - \d{{4}}-\d{{2}}-\d{{2}}$", text, flags=re.M)


def test_ci_runs_the_docs_build_lint_format_and_types():
    """Issue 14: `mkdocs build --strict`, `ruff check`, `ruff format --check` and `mypy` run in CI (.ci/run),
    after the install, as commands (not comments), with `set -e` so that a failure fails the run."""
    script = (ROOT / ".ci" / "run").read_text()
    lines = [line.strip() for line in script.splitlines() if line.strip() and not line.strip().startswith("#")]
    assert "set -euo pipefail" in lines

    def runs(*words):
        return any(all(w in line.split() for w in words) for line in lines)

    assert runs(".venv/bin/mkdocs", "build", "--strict")
    assert runs(".venv/bin/ruff", "check")
    assert runs(".venv/bin/ruff", "format", "--check")
    assert runs(".venv/bin/mypy")
    assert runs(".venv/bin/python", "-m", "pytest")
