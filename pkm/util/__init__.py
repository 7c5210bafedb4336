"""Small shared helpers: all-or-nothing output folders and progress reporting."""

from __future__ import annotations

__all__ = ["progress", "staging"]
