"""Old flat module paths (``pkm.closed_form``, ``pkm.loader``, ...) as aliases of the
layered ones (``pkm.paper.closed_form``, ``pkm.core.loader``, ...).

The public modules ``pkm.batch``, ``pkm.planner`` and ``pkm.toolpath`` stay as
plain aliases; every other old path still imports for one release but emits a
``DeprecationWarning`` naming the new path.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings

__all__ = ["ALIASES", "PUBLIC", "install"]

#: old module name (below ``pkm``) -> new module path (below ``pkm``)
ALIASES = {
    "closures": "core.sidecar",
    "loader": "describe.bundled",
    "robot": "core.robot",
    "forward": "core.forward",
    "jacobian": "core.jacobian",
    "design": "paper.design",
    "frames": "paper.frames",
    "analytic": "paper.analytic",
    "closed_form": "paper.closed_form",
    "batch": "paper.batch",
    "description": "describe.description",
    "urdf_gen": "describe.urdf_gen",
    "mjcf_gen": "describe.mjcf_gen",
    "fivebar": "describe.fivebar",
    "export": "describe.export",
    "assets": "describe.assets",
    "staging": "util.staging",
    "progress": "util.progress",
    "isotropy": "reproduction.isotropy",
    "workspace": "reproduction.workspace",
    "singularity": "reproduction.singularity",
    "condition": "reproduction.condition",
    "cases": "reproduction.cases",
    "error_study": "reproduction.error_study",
    "figures": "reproduction.figures",
    "reproduce": "reproduction.reproduce",
    "report_jacobian": "reproduction.report_jacobian",
    "redundancy": "analysis.redundancy",
    "toolpath": "planning.toolpath",
    "planner": "planning.planner",
    "plan_output": "planning.plan_output",
}
#: old paths that are public API and do not warn
PUBLIC = frozenset({"batch", "planner", "toolpath"})


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, old: str, new: str):
        self.old, self.new = old, new

    def create_module(self, spec):
        if self.old not in PUBLIC:
            warnings.warn(f"pkm.{self.old} is deprecated; import pkm.{self.new}", DeprecationWarning, stacklevel=2)
        return importlib.import_module(f"pkm.{self.new}")

    def exec_module(self, module):  # the target module is already executed
        return None


class _AliasFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        head, _, tail = fullname.partition(".")
        if head != "pkm" or tail not in ALIASES:
            return None
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(tail, ALIASES[tail]))


def install() -> None:
    """Put the alias finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
        sys.meta_path.append(_AliasFinder())
