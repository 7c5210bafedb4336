"""Headless Chromium helpers for the viewer tests (Debian's chromium; flags from ECOSYSTEM.md)."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

import numpy as np

_TIMEOUT_S = 60  # one screenshot (a few seconds on an idle machine)
_ATTEMPTS = 3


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

    err = ""
    for _ in range(_ATTEMPTS):  # headless Chromium now and then hangs on a page (seen once in 300 shots)
        with tempfile.TemporaryDirectory() as prof:
            p = subprocess.Popen(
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
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                start_new_session=True,  # its own process group: a hung browser is killed whole
            )
            try:
                _, err = p.communicate(timeout=_TIMEOUT_S)
                break
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                _, err = p.communicate()
                err = f"Chromium hung for {_TIMEOUT_S} s: {err}"
                out.unlink(missing_ok=True)
    assert out.is_file(), err[-2000:]
    img = mpimg.imread(str(out))
    return (img[..., :3] * 255).astype(np.uint8)


def colour_pixels(img: np.ndarray, rgb, tol: int = 45) -> int:
    """Number of pixels within ``tol`` (per channel) of ``rgb`` (0-255)."""
    return int(np.all(np.abs(img.astype(int) - np.array(rgb)) <= tol, axis=-1).sum())
