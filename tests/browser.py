"""Headless Chromium helpers for the viewer tests (Debian's chromium; flags from ECOSYSTEM.md)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np


def chromium() -> str | None:
    """Path of a Chromium binary, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def screenshot(url: str, out: Path, budget_ms: int = 8000) -> np.ndarray:
    """Render ``url`` headless and return the RGB pixels (H, W, 3) of the screenshot."""
    import matplotlib.image as mpimg

    with tempfile.TemporaryDirectory() as prof:
        r = subprocess.run(
            [
                chromium(),
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--enable-unsafe-swiftshader",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                f"--user-data-dir={prof}",
                "--window-size=800,600",
                f"--virtual-time-budget={budget_ms}",
                f"--screenshot={out}",
                url,
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert out.is_file(), r.stderr[-2000:]
    img = mpimg.imread(str(out))
    return (img[..., :3] * 255).astype(np.uint8)


def colour_pixels(img: np.ndarray, rgb, tol: int = 45) -> int:
    """Number of pixels within ``tol`` (per channel) of ``rgb`` (0-255)."""
    return int(np.all(np.abs(img.astype(int) - np.array(rgb)) <= tol, axis=-1).sum())
