"""The MeshCat viewer in a real browser (headless Chromium), static export, overlays, errors."""

import numpy as np
import pytest

import pkm

viz = pytest.importorskip("viz")
pytest.importorskip("meshcat")

from .browser import chromium, colour_pixels, screenshot  # noqa: E402

ORANGE = (242, 140, 26)  # link AC, rgba (0.95, 0.55, 0.10)
GREEN = (51, 178, 77)  # link BC, rgba (0.2, 0.7, 0.3)

needs_browser = pytest.mark.skipif(chromium() is None, reason="no Chromium on this machine (apt-get install chromium)")


@pytest.fixture
def viewer():
    v = viz.Viewer(pkm.load("assisted_pkm"))
    yield v
    v.close()
    assert not v.server.running


@needs_browser
def test_live_page_shows_the_mechanism_and_changes_with_the_configuration(viewer, tmp_path):
    viewer.display([1.0, 1.0, 0.0])
    a = screenshot(viewer.url, tmp_path / "a.png")
    assert colour_pixels(a, ORANGE) > 200 and colour_pixels(a, GREEN) > 200
    viewer.display([0.5, 1.3, 0.8])
    b = screenshot(viewer.url, tmp_path / "b.png")
    assert colour_pixels(b, ORANGE) > 200
    changed = np.any(np.abs(a.astype(int) - b.astype(int)) > 40, axis=-1).mean()
    assert changed > 0.005, changed


@needs_browser
def test_static_export_opens_and_shows_the_mechanism(viewer, tmp_path):
    viewer.display([0.8, 0.9, 0.2])
    page = tmp_path / "scene.html"
    viewer.save_static(page)
    assert page.stat().st_size > 100_000
    img = screenshot(page.as_uri(), tmp_path / "s.png")
    assert colour_pixels(img, ORANGE) > 200 and colour_pixels(img, GREEN) > 200


def test_server_listens_on_loopback_only(viewer):
    port = int(viewer.url.rsplit(":", 1)[1].split("/")[0])
    from pathlib import Path

    rows = [line.split() for line in Path("/proc/net/tcp").read_text().splitlines()[1:]]
    listening = [r[1] for r in rows if r[3] == "0A" and int(r[1].split(":")[1], 16) == port]
    assert listening and all(addr.startswith("0100007F") for addr in listening), listening
    with open("/proc/net/tcp6") as f6:
        rows6 = [line.split() for line in f6.read().splitlines()[1:]]
    assert not [r for r in rows6 if r[3] == "0A" and int(r[1].split(":")[1], 16) == port]


def test_bad_values_raise_and_leave_the_viewer_usable(viewer):
    q = viewer.display([0.9, 0.9, 0.0])
    with pytest.raises(pkm.UnreachableError):
        viewer.display([1.5, 1.5, 0.0])
    with pytest.raises(pkm.JointLimitError):
        viewer.display([0.9, 0.9, 5.0])
    np.testing.assert_array_equal(viewer.q, q)
    viewer.display([0.8, 0.8, 0.1])  # still works
    assert viewer.closed


def test_overlays_and_open_closure_is_flagged(viewer):
    q = viewer.display([0.7559, 0.7559, 0.0])
    assert viewer.kappa == pytest.approx(1.0, abs=1e-3)
    assert viz.kappa_colour(viewer.kappa) == 0x00FF00
    assert viz.kappa_colour(float("inf")) == 0xFF0000
    bad = q.copy()
    bad[1] += 0.3
    viewer.display_q(bad)  # shown as given, closure overlay red
    assert viewer.closed is False
    viewer.show_frames("table", "tool")
    with pytest.raises(pkm.PkmError):
        viewer.show_frames("nope")


def test_animation_and_path_following(viewer):
    seq = np.linspace([0.8, 0.8, -0.5], [1.0, 0.7, 0.5], 10)
    qs = viewer.animate(seq, sleep=False)
    assert len(qs) == 10 and len(viewer.trace) >= 2
    with pytest.raises(pkm.UnreachableError, match="frame 1"):
        viewer.animate([[0.8, 0.8, 0.0], [1.5, 1.5, 0.0]], sleep=False)
    viewer.clear_trace()
    start = viewer.display([0.8, 0.8, 0.0])
    p0 = viewer.robot.frame_position(start, "tool", "table")[:2]
    path = [p0 + [0.05 * k, 0.0] for k in range(1, 6)]
    qs = viewer.follow_path(path, [0.8, 0.8, 0.0])
    end = viewer.robot.frame_position(qs[-1], "tool", "table")[:2]
    np.testing.assert_allclose(end, path[-1], atol=1e-6)


def test_case_viewer_and_other_design():
    v = viz.case_viewer(3)
    try:
        assert v.kappa == pytest.approx(1.0, abs=1e-9)
        v.set_robot(pkm.load("fivebar"))
        v.display([1.9, 1.2])
        assert v.reference == "world"
    finally:
        v.close()


def test_view_cli_static(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "v.html"
    r = subprocess.run(
        [sys.executable, "-m", "pkm.cli", "view", "--case", "2", "--static", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 100_000 and "kappa_op = 1.0000" in r.stdout
    r = subprocess.run(
        [sys.executable, "-m", "pkm.cli", "view", "--rho", "1.5", "1.5", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "cannot close" in r.stderr and "Traceback" not in r.stderr


@needs_browser
def test_mjcf_robot_in_the_viewer(tmp_path):
    from pkm.describe.export import export_mjcf

    robot = pkm.load(export_mjcf(pkm.Design(), tmp_path))
    with viz.Viewer(robot) as v:
        v.display([0.8, 0.9, 0.1])
        page = tmp_path / "m.html"
        v.save_static(page)
    img = screenshot(page.as_uri(), tmp_path / "m.png")
    assert colour_pixels(img, ORANGE) > 200 and colour_pixels(img, GREEN) > 200
