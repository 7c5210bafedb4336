"""The generic closed-loop core: closure sidecars (the community format, ``sidecar``),
joint conversions (``conversions``), checks of XML before Pinocchio (``xmlcheck``),
loading URDF and MJCF (``loader``; MJCF compiled by MuJoCo, ``mjcf``), mobility and
idle/undriven motions (``mobility``), the robot and its constraints, forward kinematics,
the closed-loop Jacobian, task rows (``task``), home, the default task and one assembly
mode (``home``), inverse kinematics (``inverse``), and extension points for the layers
above (``hooks``).

It imports nothing of ``pkm.paper``, ``pkm.describe`` or any layer above
(tests/test_layering.py); bundled assets and designs are resolved in
:mod:`pkm.describe.bundled`."""

from __future__ import annotations

import importlib

__all__ = [
    "conversions",
    "forward",
    "home",
    "hooks",
    "inverse",
    "jacobian",
    "loader",
    "mjcf",
    "mobility",
    "robot",
    "sidecar",
    "task",
    "xmlcheck",
]


def __getattr__(name: str):
    """Submodules load on first attribute access (``pkm.paper.batch``)."""
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
