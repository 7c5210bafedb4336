"""The viewer on a community robot (shared/robots/5bar_linkage): meshes from
``package:///name.stl`` resolved against the robot's folder, shown closed, in headless Chromium.
Kinematics without the meshes: the same robot loads from a folder that has none."""

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import pkm

from .browser import chromium, screenshot
from .closing import closed_configuration

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "robots"
FIVEBAR = SHARED / "5bar_linkage"
needs_shared = pytest.mark.skipif(
    not FIVEBAR.is_dir(), reason=f"{FIVEBAR} is absent (CI keeps a copy of shared/ beside the clone)"
)
#: its two closing joints share one rotation: the loader's idle-motion warning is expected
pytestmark = pytest.mark.filterwarnings("ignore:.*idle motion:pkm.errors.PkmWarning")


@needs_shared
def test_community_robot_loads_without_its_meshes(tmp_path):
    for f in ("robot.urdf", "robot.yaml"):
        shutil.copy(FIVEBAR / f, tmp_path / f)
    bare = pkm.load(tmp_path / "robot.urdf")  # no .stl beside it: kinematics does not read them
    full = pkm.load(FIVEBAR / "robot.urdf", package_dirs=FIVEBAR)
    q = closed_configuration(full, [0.0, 0.0])
    assert (bare.model.nq, bare.mobility) == (full.model.nq, full.mobility)
    np.testing.assert_allclose(bare.constraint_residual(q), full.constraint_residual(q), atol=0)


@needs_shared
@pytest.mark.skipif(chromium() is None, reason="no Chromium on this machine (apt-get install chromium)")
def test_viewer_shows_the_community_five_bar_closed_with_its_meshes(tmp_path):
    viz = pytest.importorskip("viz")
    pytest.importorskip("meshcat")
    robot = pkm.load(FIVEBAR / "robot.urdf", package_dirs=str(FIVEBAR))
    visuals = ET.parse(FIVEBAR / "robot.urdf").getroot().iter("visual")
    meshes = [v.find("geometry/mesh").get("filename") for v in visuals]
    assert meshes and all(m.startswith("package:///") for m in meshes)
    with viz.Viewer(robot) as v:
        geoms = v.pviz.visual_model.geometryObjects
        assert len(geoms) == len(meshes)
        for g in geoms:  # every package:/// mesh resolved to the robot folder's file
            assert Path(g.meshPath).resolve().parent == FIVEBAR.resolve() and Path(g.meshPath).is_file()
        q1 = closed_configuration(robot, [0.0, 0.0])
        v.display_q(q1)
        assert v.closed
        v.frame_robot()
        a = screenshot(v.url, tmp_path / "a.png")
        shaded = int((a.max(axis=-1) < 200).sum())  # meshes are shaded; the background is >= 234
        assert shaded > 3000, shaded
        q2 = closed_configuration(robot, [0.4, -0.3])
        v.display_q(q2)
        assert v.closed
        b = screenshot(v.url, tmp_path / "b.png")
        changed = np.any(np.abs(a.astype(int) - b.astype(int)) > 40, axis=-1).mean()
        assert changed > 0.003, changed
    assert not v.server.running
