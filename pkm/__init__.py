"""pkm-kinematics: kinematic design of parallel kinematic machines on Pinocchio.

Implements Moreno & Pamanes (2011), "Isotropic Design of a 2 dof Parallel
Kinematic Machine with a Translational Workpiece Table": the 2-PRR Orthoglide
with a 1-dof table, analysed through the condition number of J_op.

Layers (each imports only those below it):

- ``pkm.errors``, ``pkm.util``: errors and small helpers;
- ``pkm.core``: the generic closed-loop core (sidecar, loader, robot,
  constraints, forward, jacobian);
- ``pkm.paper``: the paper's machine (design, frames, analytic and closed forms);
- ``pkm.describe``: descriptions, URDF/MJCF exports, bundled assets;
- ``pkm.analysis``, ``pkm.reproduction``, ``pkm.planning``: analyses, the
  paper's reproduction, the machining planner;
- ``pkm.cli``: the command line.

The names below are loaded on first use, so ``import pkm.core`` loads the core alone.
"""

from __future__ import annotations

import importlib

from pkm import _compat
from pkm.errors import (
    ClosureSpecError,
    DesignError,
    JointLimitError,
    PkmError,
    PkmWarning,
    SingularityError,
    UnreachableError,
)

_compat.install()


def _version() -> str:
    """The installed distribution's version (defined once, in pyproject.toml)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pkm-kinematics")
    except PackageNotFoundError:  # a checkout that is not installed
        return "0+unknown"


__version__ = _version()

#: public name -> "module:attribute" (or "module" for a module)
_LAZY = {
    "A_op": "pkm.paper.closed_form:A_op",
    "B_op": "pkm.paper.closed_form:B_op",
    "J_o": "pkm.paper.closed_form:J_o",
    "J_op": "pkm.paper.closed_form:J_op",
    "K_matrix": "pkm.paper.closed_form:K_matrix",
    "kappa": "pkm.paper.closed_form:kappa",
    "ClosureSpec": "pkm.core.sidecar:ClosureSpec",
    "parse_sidecar": "pkm.core.sidecar:parse_sidecar",
    "ClosedLoopRobot": "pkm.core.robot:ClosedLoopRobot",
    "Design": "pkm.paper.design:Design",
    "PRESETS": "pkm.paper.design:PRESETS",
    "load": "pkm.describe.bundled:load",
    "load_design": "pkm.describe.bundled:load_design",
    "analysis": "pkm.analysis",
    "core": "pkm.core",
    "describe": "pkm.describe",
    "paper": "pkm.paper",
    "planning": "pkm.planning",
    "reproduction": "pkm.reproduction",
    "util": "pkm.util",
    "batch": "pkm.paper.batch",
    "planner": "pkm.planning.planner",
    "toolpath": "pkm.planning.toolpath",
}

__all__ = [
    "A_op",
    "B_op",
    "ClosedLoopRobot",
    "ClosureSpec",
    "ClosureSpecError",
    "Design",
    "DesignError",
    "J_o",
    "J_op",
    "JointLimitError",
    "K_matrix",
    "PRESETS",
    "PkmError",
    "PkmWarning",
    "SingularityError",
    "UnreachableError",
    "__version__",
    "analysis",
    "batch",
    "core",
    "describe",
    "errors",
    "kappa",
    "load",
    "load_design",
    "paper",
    "parse_sidecar",
    "planner",
    "planning",
    "reproduction",
    "toolpath",
    "util",
]


def __getattr__(name: str):
    target = _LAZY.get(name)
    if target is None:
        if name in _compat.ALIASES:  # old flat module paths, e.g. pkm.closed_form
            return importlib.import_module(f"pkm.{name}")
        raise AttributeError(f"module 'pkm' has no attribute {name!r}")
    mod, _, attr = target.partition(":")
    value = importlib.import_module(mod)
    if attr:
        value = getattr(value, attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
