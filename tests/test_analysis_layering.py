"""pkm.analysis is generic: none of its modules imports the paper's machine or the reproduction."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ANALYSIS = Path(__file__).resolve().parents[1] / "pkm" / "analysis"
FORBIDDEN = ("pkm.paper", "pkm.reproduction", "pkm.describe", "pkm.planning", "pkm.cli")


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_no_analysis_module_imports_the_paper():
    files = sorted(ANALYSIS.glob("*.py"))
    assert len(files) >= 8
    for f in files:
        bad = [m for m in _imports(f) if m.startswith(FORBIDDEN)]
        assert not bad, f"{f.name} imports {bad}"


def test_importing_the_analysis_loads_nothing_of_the_paper_beyond_the_core():
    code = (
        "import sys, pkm.core.robot, pkm.core.loader, pkm.core.jacobian, pkm.core.forward\n"
        "before = set(sys.modules)\n"
        "import pkm.analysis.pipeline, pkm.analysis.report, pkm.analysis.figures\n"
        "new = sorted(m for m in set(sys.modules) - before if m.startswith(('pkm.paper', 'pkm.reproduction')))\n"
        "print(new)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"
