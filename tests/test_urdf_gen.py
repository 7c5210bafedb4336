"""URDF assets: committed files equal the generator, and real tools load them."""

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pkm
from pkm.describe.assets import asset_dir
from pkm.describe.urdf_gen import ASSET_NAMES, design_for_asset, sidecar_text, urdf_text, write_assets

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("name", ASSET_NAMES)
def test_committed_assets_equal_generator_output(name):
    d = design_for_asset(name)
    assert (ROOT / "urdf" / f"{name}.urdf").read_text() == urdf_text(d, name)
    assert (ROOT / "urdf" / f"{name}.closures.yaml").read_text() == sidecar_text(d, name)


def test_every_committed_asset_is_generated_and_vice_versa():
    from pkm.describe.assets import bundled_texts

    texts = bundled_texts()
    on_disk = {p.name for p in (ROOT / "urdf").iterdir() if p.suffix in (".urdf", ".yaml")}
    assert on_disk == set(texts), "regenerate with: python -m pkm.describe.assets urdf"
    for fname, text in texts.items():
        assert (ROOT / "urdf" / fname).read_text() == text, fname


def test_installed_asset_dir_holds_the_same_files():
    from pkm.describe.assets import bundled_texts

    for fname, text in bundled_texts().items():
        assert (asset_dir() / fname).read_text() == text


def _check_urdf() -> str | None:
    cand = Path(sys.executable).with_name("check_urdf")
    return str(cand) if cand.exists() else shutil.which("check_urdf")


@pytest.mark.parametrize("name", [*ASSET_NAMES, "fivebar"])
def test_check_urdf_accepts_assets(name):
    exe = _check_urdf()
    assert exe, "check_urdf (cmeel-urdfdom, installed with pin) not found"
    r = subprocess.run([exe, str(asset_dir() / f"{name}.urdf")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_check_urdf_rejects_a_broken_file(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text(urdf_text(pkm.Design()).replace('<parent link="slider1"/>', '<parent link="nope"/>'))
    r = subprocess.run([_check_urdf(), str(bad)], capture_output=True, text=True)
    assert r.returncode != 0


def test_generated_design_files(tmp_path):
    d = pkm.Design.from_degrees(60, 30, 0.8)
    u, s = write_assets(d, tmp_path, "mine")
    robot = pkm.load(u)
    assert robot.design == d and robot.actuated == ("rho1", "rho2", "rho3")
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    np.testing.assert_allclose(robot.lower, [0, 0, -1])
    np.testing.assert_allclose(robot.upper, [1.5, 1.5, 1])
    assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))


def test_masses_and_inertias_are_physical(assisted):
    m = assisted.model
    for k in range(1, m.njoints):
        inertia = m.inertias[k]
        assert inertia.mass > 0
        ev = np.linalg.eigvalsh(inertia.inertia)
        assert np.all(ev > 0)
        a, b, c = sorted(ev)
        assert c <= a + b + 1e-12  # triangle inequality of principal moments


@pytest.mark.parametrize("name", ASSET_NAMES)
def test_yourdfpy_forward_kinematics_equals_pinocchio(name):
    yourdfpy = pytest.importorskip("yourdfpy")
    robot = pkm.load(name)
    u = yourdfpy.URDF.load(str(asset_dir() / f"{name}.urdf"), build_scene_graph=True, load_meshes=False)
    rho = [0.8, 0.9, 0.3][: len(robot.actuated)]
    q = robot.forward(rho)
    cfg = {}
    for j in range(1, robot.model.njoints):
        cfg[robot.model.names[j]] = q[robot.model.joints[j].idx_q]
    u.update_cfg(cfg)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    for link in ("slider1", "slider2", "link_AC", "link_BC", "tool", "C_BC", "table", "workpiece"):
        T = u.get_transform(link, "base_link")
        M = data.oMf[robot.model.getFrameId(link)]
        np.testing.assert_allclose(T[:3, 3], M.translation, atol=1e-12)
        np.testing.assert_allclose(T[:3, :3], M.rotation, atol=1e-12)


def test_tree_frames_follow_the_paper(assisted):
    """Sliders measured from O along r1, r2; table frame y along r3; tool at C."""
    robot = assisted
    q = robot.forward([1.0, 1.0, 0.25])
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    oM = lambda n: data.oMf[robot.model.getFrameId(n)]  # noqa: E731
    np.testing.assert_allclose(oM("slider1").translation, [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(oM("slider2").translation, [0, -1, 0], atol=1e-12)
    s = math.sqrt(0.5)
    np.testing.assert_allclose(oM("table").translation, [0.25 * s, 0.25 * s, 0], atol=1e-12)
    np.testing.assert_allclose(oM("table").rotation[:2, 1], [s, s], atol=1e-12)
    np.testing.assert_allclose(oM("table").rotation[:2, 0], [s, -s], atol=1e-12)
    np.testing.assert_allclose(oM("tool").translation, [0, 0, 0], atol=1e-10)
