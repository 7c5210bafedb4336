"""Command-line interface ``pkm-kinematics``."""

from __future__ import annotations

from pkm.cli.main import main

__all__ = ["main"]
