"""Locating the bundled URDF assets.

In a built wheel the assets live in the package ``pkm.urdf`` (the checkout's
``urdf/`` folder mapped by setuptools); in an editable install that package may
not be importable, so the locator falls back to the checkout's ``urdf/``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .errors import PkmError

__all__ = ["asset_dir", "asset_path"]


def asset_dir() -> Path:
    """Folder holding the bundled ``*.urdf`` and ``*.closures.yaml`` files."""
    try:
        d = Path(str(resources.files("pkm.urdf")))
        if (d / "assisted_pkm.urdf").is_file():
            return d
    except (ModuleNotFoundError, TypeError):
        pass
    d = Path(__file__).resolve().parent.parent / "urdf"
    if (d / "assisted_pkm.urdf").is_file():
        return d
    raise PkmError("the bundled URDF assets are missing: reinstall pkm-kinematics")


def asset_path(name: str) -> Path:
    """Path of the bundled ``<name>.urdf``."""
    p = asset_dir() / f"{name}.urdf"
    if not p.is_file():
        raise PkmError(f"no bundled asset '{name}' (looked for {p})")
    return p
