"""Analyses of any loaded closed-loop robot (generic; imports nothing about the paper)."""

from __future__ import annotations

__all__ = ["redundancy"]
