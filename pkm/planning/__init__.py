"""Tool paths and planning: the table/PKM planner of the paper and its outputs, and the planner of
any robot (:func:`plan_robot`)."""

from __future__ import annotations

import importlib

__all__ = [
    "feed_profile",
    "gcode",
    "limits",
    "optimal",
    "path_file",
    "plan_output",
    "plan_robot",
    "planner",
    "robot_plan",
    "robot_plan_output",
    "toolpath",
]


def __getattr__(name: str):
    """Submodules load on first attribute access (``pkm.planning.planner``); ``plan_robot``
    is :func:`pkm.planning.robot_plan.plan_robot`."""
    if name == "plan_robot":
        from pkm.planning.robot_plan import plan_robot

        return plan_robot
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
