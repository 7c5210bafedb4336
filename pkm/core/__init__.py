"""The generic closed-loop core: closure sidecars, loading, the robot, constraints,
forward kinematics and the closed-loop Jacobian. It knows nothing of the paper's machine."""

from __future__ import annotations

import importlib

__all__ = ["conversions", "forward", "hooks", "jacobian", "loader", "robot", "sidecar", "xmlcheck"]


def __getattr__(name: str):
    """Submodules load on first attribute access (``pkm.paper.batch``)."""
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
