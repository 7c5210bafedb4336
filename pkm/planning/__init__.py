"""Cooperative machining: tool paths, the table/PKM planner and its outputs."""

from __future__ import annotations

__all__ = ["plan_output", "planner", "toolpath"]
