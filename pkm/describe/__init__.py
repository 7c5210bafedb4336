"""Machine descriptions and exports: the neutral description, URDF and MJCF writers,
the bundled assets and the five-bar."""

from __future__ import annotations

import importlib

__all__ = ["assets", "bundled", "description", "export", "fivebar", "mjcf_gen", "urdf_gen"]


def __getattr__(name: str):
    """Submodules load on first attribute access (``pkm.paper.batch``)."""
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
