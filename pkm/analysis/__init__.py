"""Analyses of any loaded closed-loop robot (generic; imports nothing about the paper).

- :func:`analyze` (``pkm.analysis.pipeline``): workspace, conditioning and
  classified singularities on an actuated grid, by continuation;
- submodules ``sampling`` (grid, continuation), ``workspace`` (areas),
  ``conditioning`` (kappa, GCI, best configuration), ``singularities``,
  ``report`` (the analysis.json document), ``figures``, ``redundancy``.
"""

from __future__ import annotations

import importlib

__all__ = [
    "Analysis",
    "analyze",
    "conditioning",
    "figures",
    "pipeline",
    "redundancy",
    "report",
    "sampling",
    "singularities",
    "workspace",
]

#: names defined in a submodule -> that submodule
_ATTRS = {"Analysis": "pipeline", "analyze": "pipeline"}


def __getattr__(name: str):
    """Submodules (and ``analyze``/``Analysis``) load on first attribute access."""
    if name in _ATTRS:
        return getattr(importlib.import_module(f"{__name__}.{_ATTRS[name]}"), name)
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
