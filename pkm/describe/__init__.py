"""Machine descriptions and exports: the neutral description, URDF and MJCF writers,
the bundled assets and the five-bar."""

from __future__ import annotations

__all__ = ["assets", "description", "export", "fivebar", "mjcf_gen", "urdf_gen"]
