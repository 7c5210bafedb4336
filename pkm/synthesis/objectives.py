"""The objectives of a synthesis, each a number of one design.

============  ==========  ==========================================================
name          sense       what
============  ==========  ==========================================================
isotropy      minimise    the smallest kappa the design reaches anywhere in its
                          workspace (the paper's criterion: 1 is isotropic), from
                          :func:`pkm.analysis.analyze` (grid, then refined)
kappa_max     minimise    the largest kappa over the task region (needs a region)
gci           maximise    mean of 1/kappa over the region when one is given, else the
                          analysis' global conditioning index over the workspace
workspace     maximise    reached area (m^2, rows xy) or volume (m^3, rows xyz) of
                          the analysis (``workspace_area_m2`` / ``workspace_volume_m3``)
size          minimise    sum of the link lengths (m): distances between consecutive
                          joint and fixed-frame origins along the tree; or a user
                          expression of the parameters (``size_expr``)
============  ==========  ==========================================================

The optimisers minimise ``sign * value`` (sign -1 for the maximised ones).
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np

from pkm.errors import PkmError
from pkm.util.text import brief

__all__ = ["NEEDS_ANALYSIS", "NEEDS_REGION", "OBJECTIVES", "SENSE", "check_objectives", "link_lengths", "size_expr"]

#: objective -> +1 (minimised) or -1 (maximised)
SENSE = {"isotropy": 1, "kappa_max": 1, "gci": -1, "workspace": -1, "size": 1}
OBJECTIVES = tuple(SENSE)
#: objectives computed from a workspace analysis of the design
NEEDS_ANALYSIS = {"isotropy", "workspace"}
#: objectives that need a task region
NEEDS_REGION = {"kappa_max"}


def check_objectives(names) -> tuple[str, ...]:
    """Validated objective names (no repeats, at least one)."""
    if isinstance(names, str):
        names = [n for n in names.replace(",", " ").split() if n]
    names = tuple(names)
    bad = [n for n in names if n not in SENSE]
    if bad or not names:
        raise PkmError(f"unknown objective(s) {brief(bad)}; objectives: {', '.join(OBJECTIVES)}")
    if len(set(names)) != len(names):
        raise PkmError(f"objectives repeat a name: {', '.join(names)}")
    return names


def link_lengths(robot) -> float:
    """Sum (m) of the distances between consecutive joint origins, and from each fixed
    frame (a URDF fixed joint) to its parent's origin, along the kinematic tree."""
    import pinocchio as pin

    m = robot.model
    total = sum(float(np.linalg.norm(m.jointPlacements[j].translation)) for j in range(1, m.njoints))
    for f in m.frames:
        if f.type != pin.FrameType.FIXED_JOINT:
            continue
        p = f.placement.translation
        parent = m.frames[f.parentFrame] if f.parentFrame < len(m.frames) else None
        if parent is not None and parent.parentJoint == f.parentJoint and parent.type != pin.FrameType.JOINT:
            p = p - parent.placement.translation
        total += float(np.linalg.norm(p))
    return total


_OPS: dict[type, Callable[..., Any]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
    ast.USub: operator.neg,
    ast.UAdd: operator.pos,
}
_FUNCS = {k: getattr(math, k) for k in ("sqrt", "sin", "cos", "tan", "hypot", "exp", "log")} | {
    "abs": abs,
    "min": min,
    "max": max,
}


def size_expr(expr: str, values: dict) -> float:
    """Evaluate an arithmetic expression of the parameters (``"l1 + l2"``; + - * / **,
    sqrt, sin, cos, tan, hypot, exp, log, abs, min, max, pi).

    Raises:
        PkmError: anything else in the expression, or an unknown name.
    """
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError:
        raise PkmError(f"size expression {brief(expr)} is not an arithmetic expression") from None

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.operand))
        if isinstance(node, ast.Name):
            if node.id in values:
                return float(values[node.id])
            if node.id == "pi":
                return math.pi
            raise PkmError(f"size expression {brief(expr)}: unknown name '{node.id}'; parameters: {', '.join(values)}")
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in _FUNCS
            and not node.keywords
        ):
            return float(_FUNCS[node.func.id](*(ev(a) for a in node.args)))
        raise PkmError(f"size expression {brief(expr)}: only arithmetic on the parameters is allowed")

    try:
        return float(ev(tree))
    except (ArithmeticError, ValueError, TypeError) as exc:
        if isinstance(exc, PkmError):
            raise
        raise PkmError(f"size expression {brief(expr)}: {exc}") from None
