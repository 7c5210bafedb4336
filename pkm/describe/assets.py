"""Locating the bundled URDF assets.

In a built wheel the assets live in ``pkm/urdf/`` (the checkout's ``urdf/``
folder mapped by setuptools to the data package ``pkm.urdf``); in an editable
install that folder is absent, so the locator falls back to the checkout's
``urdf/`` next to ``pkm/``.
"""

from __future__ import annotations

from pathlib import Path

from pkm.errors import PkmError

__all__ = ["asset_dir", "asset_path", "bundled_texts", "regenerate"]


def asset_dir() -> Path:
    """Folder holding the bundled ``*.urdf`` and ``*.closures.yaml`` files."""
    here = Path(__file__).resolve().parent.parent  # the pkm package folder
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


def bundled_texts() -> dict[str, str]:
    """File name -> text of every bundled asset, as the generators write them."""
    from pkm.describe.fivebar import FIVEBAR_NAME, fivebar_sidecar_text, fivebar_urdf_text
    from pkm.describe.urdf_gen import ASSET_NAMES, design_for_asset, sidecar_text, urdf_text

    out = {}
    for name in ASSET_NAMES:
        d = design_for_asset(name)
        out[f"{name}.urdf"] = urdf_text(d, name)
        out[f"{name}.closures.yaml"] = sidecar_text(d, name)
    out[f"{FIVEBAR_NAME}.urdf"] = fivebar_urdf_text()
    out[f"{FIVEBAR_NAME}.closures.yaml"] = fivebar_sidecar_text()
    return out


def regenerate(folder) -> list[Path]:
    """Write every bundled asset into ``folder`` (``python -m pkm.describe.assets urdf``)."""
    folder = Path(folder)
    paths = []
    for fname, text in bundled_texts().items():
        (folder / fname).write_text(text)
        paths.append(folder / fname)
    return paths


if __name__ == "__main__":
    import sys

    for p in regenerate(sys.argv[1] if len(sys.argv) > 1 else "urdf"):
        print(p)
