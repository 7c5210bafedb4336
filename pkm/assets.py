"""Locating the bundled URDF assets.

In a built wheel the assets live in ``pkm/urdf/`` (the checkout's ``urdf/``
folder mapped by setuptools to the data package ``pkm.urdf``); in an editable
install that folder is absent, so the locator falls back to the checkout's
``urdf/`` next to ``pkm/``.
"""

from __future__ import annotations

from pathlib import Path

from .errors import PkmError

__all__ = ["asset_dir", "asset_path"]


def asset_dir() -> Path:
    """Folder holding the bundled ``*.urdf`` and ``*.closures.yaml`` files."""
    here = Path(__file__).resolve().parent
    for d in (here / "urdf", here.parent / "urdf"):  # wheel layout, then the checkout
        if (d / "assisted_pkm.urdf").is_file():
            return d
    raise PkmError("the bundled URDF assets are missing: reinstall pkm-kinematics")


def asset_path(name: str) -> Path:
    """Path of the bundled ``<name>.urdf``."""
    p = asset_dir() / f"{name}.urdf"
    if not p.is_file():
        raise PkmError(f"no bundled asset '{name}' (looked for {p})")
    return p
