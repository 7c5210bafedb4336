"""The package's layers: each imports only the layers below it, and the core loads alone.

Layers, bottom to top (pkm/__init__.py): errors and util; core; paper; describe;
analysis; reproduction; planning (its output reuses the reproduction's plotting); cli. ``viz`` sits
above pkm; pkm never imports it.
"""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "pkm"

#: layer -> rank (a module may import only modules of a lower or equal rank, equal = same layer)
RANK = {
    "errors": 0,
    "util": 0,
    "core": 1,
    "paper": 2,
    "describe": 3,
    "analysis": 4,
    "reproduction": 5,
    "planning": 6,
    "synthesis": 7,
    "cli": 8,
}
#: top-level glue that may import any layer (lazy public API, deprecated aliases)
GLUE = {"__init__", "_compat"}
#: layers that must not share a rank's modules with each other
ABOVE_CORE = (
    "pkm.paper",
    "pkm.describe",
    "pkm.analysis",
    "pkm.reproduction",
    "pkm.planning",
    "pkm.synthesis",
    "pkm.cli",
    "viz",
)


def _layer(parts: list[str]) -> str | None:
    """Layer of a module path below pkm (``['core', 'loader']`` -> 'core')."""
    if not parts:
        return None
    head = parts[0].removesuffix(".py")
    return head


def _public_module(name: str) -> str:
    """Module that ``from pkm import name`` loads: a lazy public name's module, a
    subpackage, or pkm.errors for the names defined eagerly in pkm/__init__.py."""
    import pkm

    target = pkm._LAZY.get(name)
    if target:
        return target.partition(":")[0]
    if name in pkm._compat.ALIASES:
        return f"pkm.{pkm._compat.ALIASES[name]}"
    return "pkm.errors"  # __version__, the error classes: no layer above is loaded


def _imports(path: Path) -> list[tuple[int, str]]:
    """Every ``pkm.*`` / ``viz`` module imported anywhere in the file (top level or inside
    functions), with its line."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
            # "from pkm import X": the module behind X (a subpackage, or a lazy public name)
            if node.module == "pkm":
                out.pop()
                out += [(node.lineno, _public_module(a.name)) for a in node.names]
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
            if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
                out.append((node.lineno, node.args[0].value))
    return [(ln, m) for ln, m in out if m == "viz" or m.startswith(("viz.", "pkm.", "pkm"))]


def _violations() -> list[str]:
    bad = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).with_suffix("").parts
        src = _layer(list(rel))
        if src in GLUE:
            continue
        if src not in RANK:
            bad.append(f"{path}: module of no known layer ({src}); add it to RANK")
            continue
        for line, mod in _imports(path):
            if mod == "viz" or mod.startswith("viz."):
                bad.append(f"{path}:{line} imports {mod} (pkm never imports viz)")
                continue
            parts = mod.split(".")[1:]
            dst = _layer(parts)
            if dst is None or dst in GLUE:  # "import pkm" / pkm._compat from a layer: the glue
                if src != "cli":
                    bad.append(f"{path}:{line} imports {mod} (the top-level API) from layer {src}")
                continue
            if dst not in RANK:
                continue  # a name that is not a pkm module (e.g. from pkm import PkmError handled above)
            if RANK[dst] > RANK[src] or (
                RANK[dst] == RANK[src]
                and dst != src
                and src != "util"
                and dst != "util"
                and src != "errors"
                and dst != "errors"
            ):
                bad.append(f"{path}:{line} ({src}) imports {mod} ({dst}): a layer above or beside it")
    return bad


def test_static_layering():
    bad = _violations()
    assert not bad, "\n".join(bad)


def test_static_check_sees_a_violation(tmp_path, monkeypatch):
    """The checker itself: an upward import planted in a copy of the core is reported."""
    fake = tmp_path / "pkm"
    (fake / "core").mkdir(parents=True)
    (fake / "core" / "bad.py").write_text("def f():\n    from pkm.paper.design import Design\n")
    (fake / "paper").mkdir()
    (fake / "paper" / "ok.py").write_text("from pkm.core.robot import ClosedLoopRobot\n")
    monkeypatch.setattr(sys.modules[__name__], "PKG", fake)
    bad = _violations()
    assert len(bad) == 1 and "bad.py:2" in bad[0] and "pkm.paper.design" in bad[0]


_CHILD = r"""
import json, sys, warnings
warnings.simplefilter("error")
import pkm.core
from pkm.core import loader, forward, jacobian, sidecar, conversions, hooks, robot, xmlcheck
urdf = '''<robot name="two">
  <link name="base"/><link name="l1"/><link name="l2"/>
  <joint name="q1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="q2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>'''
r = loader.load(urdf)
q = r.forward([0.1, 0.2])
J = r.jacobian(q, frame="l2", reference="world", rows="xy")
print(json.dumps({"modules": sorted(m for m in sys.modules if m.startswith(("pkm", "viz"))),
                  "nq": r.model.nq, "J": list(map(list, J))}))
"""


def test_the_core_loads_and_runs_alone():
    r = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=120, cwd=str(PKG.parent))
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["nq"] == 2 and len(out["J"]) == 2
    leaked = [
        m for m in out["modules"] if m == "viz" or m.startswith(tuple(p + "." for p in ABOVE_CORE)) or m in ABOVE_CORE
    ]
    assert not leaked, f"importing the core loaded {leaked}"
    assert "pkm.core.loader" in out["modules"]


def test_paper_gives_its_seed_to_its_robots_and_registers_nothing():
    """Importing a module never changes what forward returns: the paper's working-mode
    seed is its robots' own (set at load), not a global hook."""
    import pkm
    import pkm.paper  # noqa: F401
    import pkm.paper.robot  # noqa: F401
    from pkm.core import hooks
    from pkm.paper.seed import working_mode_seed

    assert working_mode_seed not in hooks.seed_functions()
    assert pkm.load("assisted_pkm").seed_function is working_mode_seed
    assert pkm.load("fivebar").seed_function is None


def test_seed_hook_registry():
    import numpy as np

    import pkm
    from pkm.core import hooks

    fb = pkm.load("fivebar")
    calls = []

    def mine(robot, actuated):
        calls.append(robot.name)
        return np.full(robot.model.nq, 0.25) if robot is fb else None

    hooks.register_seed(mine)
    hooks.register_seed(mine)  # once only
    try:
        assert hooks.seed_functions().count(mine) == 1
        q = hooks.default_seed(fb, np.array([0.1, 0.2]))
        np.testing.assert_array_equal(q[fb.actuated_idx_q], [0.1, 0.2])  # actuated values always set
        assert np.all(np.delete(q, fb.actuated_idx_q) == 0.25) and calls
    finally:
        hooks.unregister_seed(mine)
    assert mine not in hooks.seed_functions()
    with pytest.raises(TypeError):
        hooks.register_seed(5)
