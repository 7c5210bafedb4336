"""Cooperative machining: tool paths, the table/PKM planner and its outputs."""

from __future__ import annotations

import importlib

__all__ = ["feed_profile", "gcode", "limits", "optimal", "path_file", "plan_output", "planner", "toolpath"]


def __getattr__(name: str):
    """Submodules load on first attribute access (``pkm.planning.planner``)."""
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
