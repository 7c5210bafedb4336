"""Small shared helpers: all-or-nothing output folders, bounded reads of input files, progress reporting,
bounded reprs for messages."""

from __future__ import annotations

import importlib

__all__ = ["files", "progress", "staging", "text"]


def __getattr__(name: str):
    """Submodules load on first attribute access (``pkm.paper.batch``)."""
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
