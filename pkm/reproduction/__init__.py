"""Reproducing the paper: isotropy, workspaces, singularities, condition maps, the
three cases, the velocity-error study, figures and reports."""

from __future__ import annotations

import importlib

__all__ = [
    "cases",
    "condition",
    "error_study",
    "figures",
    "isotropy",
    "report_jacobian",
    "reproduce",
    "singularity",
    "workspace",
]


def __getattr__(name: str):
    """Submodules load on first attribute access (``pkm.paper.batch``)."""
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
