"""``pkm-kinematics view ROBOT``: any robot in MeshCat, framed whole, its links coloured, kappa of its task rows.

The Delta and the 3-RRR of tests/tool_fixtures.py (links without a material) are written as
static pages and rendered in headless Chromium; the camera box and kappa are checked against
the fixtures' own geometry and analytic Jacobian.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pkm

from . import tool_fixtures as fx
from .browser import chromium, colour_pixels, screenshot

viz = pytest.importorskip("viz")
pytest.importorskip("meshcat")

ROOT = Path(__file__).resolve().parents[1]
needs_browser = pytest.mark.skipif(chromium() is None, reason="no Chromium on this machine (apt-get install chromium)")


def view(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "pkm.cli", "view", *args], capture_output=True, text=True, timeout=300, cwd=cwd
    )


def _foreground(img: np.ndarray) -> np.ndarray:
    """Pixels that are not the page's grey-white background (nor meshcat's control bar at the top)."""
    img = img[30:]
    spread = img.max(-1).astype(int) - img.min(-1)
    return (spread > 40) | (img.max(-1) < 200)


@needs_browser
@pytest.mark.parametrize("name, build", [("delta", fx.delta), ("rrr3", fx.rrr3)])
def test_static_page_shows_the_whole_robot_in_its_default_colours(tmp_path, name, build):
    urdf = fx.write(tmp_path, name, build())
    r = view(str(urdf), "--static", "page.html", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    img = screenshot((tmp_path / "page.html").as_uri(), tmp_path / "page.png")
    fg = _foreground(img)
    ys, xs = np.nonzero(fg)
    h, w = fg.shape
    # the robot spans a good part of the screenshot and is not cut by its edges
    assert xs.max() - xs.min() > 0.5 * w and ys.max() - ys.min() > 0.2 * h, (xs.min(), xs.max(), ys.min(), ys.max())
    assert xs.min() > 0 and xs.max() < w - 1 and ys.max() < h - 1
    # links without a material: at least four of the default colours, each on many pixels
    counts = [colour_pixels(img, [round(255 * c) for c in col[:3]], tol=40) for col in viz.DEFAULT_COLOURS]
    assert sum(c > 300 for c in counts) >= 4, counts


def test_links_without_material_get_distinct_colours_and_the_camera_box_holds_the_geometry(tmp_path):
    robot = pkm.load(fx.write(tmp_path, "delta", fx.delta()))
    with viz.Viewer(robot) as v:
        q = v.display([0.0, 0.0, 0.0])
        colours = {}
        for g in v.visual_model.geometryObjects:
            colours.setdefault(g.parentFrame, set()).add(tuple(np.round(g.meshColor, 3)))
        assert all(len(c) == 1 for c in colours.values())  # one colour per link
        distinct = {next(iter(c)) for c in colours.values()}
        assert len(distinct) == min(len(colours), len(viz.DEFAULT_COLOURS))
        lo, hi = v.geometry_box(q)
        # from the fixture: the top of the base disk (z 0.02 + 0.01) is the highest point, the
        # disk (r R + 0.06) the extent in -x; the effector sphere (r 0.03) at P0 = (0, 0, -h) is
        # inside, with the forearms' ends (r 0.008, their boxes: at most 0.008 sqrt(3) out) below
        R, la, lb = fx.DELTA["R"], fx.DELTA["la"], fx.DELTA["lb"]
        h0 = math.sqrt(lb**2 - (R + la) ** 2)
        np.testing.assert_allclose([hi[2], lo[0]], [0.03, -(R + 0.06)], atol=1e-9)
        assert -h0 - 0.03 - 0.008 * math.sqrt(3) - 0.01 <= lo[2] <= -h0 - 0.03
        # the arm of leg 1 (box to x = R + la) and its knuckle (sphere r 0.02 at x = R + la)
        assert R + la + 0.02 <= hi[0] <= R + la + 0.05
        # the camera looks at the box centre (moved to the scene's origin) from outside the box
        np.testing.assert_allclose(v.camera["target"], 0.5 * (lo + hi), atol=1e-12)
        assert np.linalg.norm(v.camera["position"] - v.camera["target"]) > 0.5 * np.linalg.norm(hi - lo)


def test_kappa_is_that_of_the_task_rows(tmp_path):
    urdf = fx.write(tmp_path, "delta", fx.delta())
    qa = [0.2, -0.1, 0.3]
    r = view(str(urdf), "--values", *(f"{math.degrees(v)!r}" for v in qa), "--static", "d.html", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    m = re.search(r"kappa of effector in world, rows xyz = ([0-9.]+)", r.stdout)
    assert m, r.stdout
    assert float(m[1]) == pytest.approx(np.linalg.cond(fx.delta_jacobian(qa)), abs=1e-4)
    # the biglide of examples/: its x, y rows, values in m
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import biglide
    finally:
        sys.path.pop(0)
    r = view(str(ROOT / "examples" / "biglide.urdf"), "--values", "0.05", "-0.05", "--static", "b.html", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    m = re.search(r"rows xy = ([0-9.]+)", r.stdout)
    assert m and float(m[1]) == pytest.approx(np.linalg.cond(biglide.analytic_jacobian(0.05, -0.05)), abs=1e-4)
    # --rows chooses them: the Delta's x, y rows alone
    r = view(str(urdf), "--values", "0", "0", "0", "--rows", "x,y", "--static", "xy.html", cwd=tmp_path)
    m = re.search(r"rows xy = ([0-9.]+)", r.stdout)
    assert m and float(m[1]) == pytest.approx(np.linalg.cond(fx.delta_jacobian([0, 0, 0])[:2]), abs=1e-4)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--values", "1", "2"], "takes 3 value(s)"),
        (["--case", "2"], "--case describe the paper's machine"),
        (["--rows", "x,w"], "unknown task row"),
        (["--frame", "nope"], "unknown frame 'nope'"),
        (["--values", "0", "0", "170"], "joint 'q3'"),
    ],
)
def test_bad_input_one_line_no_page(tmp_path, args, needle):
    urdf = fx.write(tmp_path, "delta", fx.delta())
    r = view(str(urdf), *args, "--static", "x.html", cwd=tmp_path)
    assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "x.html").exists()
