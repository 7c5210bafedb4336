"""pkm.load: bundled assets, designs, sidecar discovery, serial robots, errors."""

import math
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pkm
from pkm import ClosureSpecError, DesignError, PkmError
from pkm.describe.assets import asset_path


def test_bundled_assets(assisted, orthoglide):
    assert assisted.actuated == ("rho1", "rho2", "rho3")
    assert assisted.mobility == 3 and len(assisted.constraint_models) == 1
    assert orthoglide.actuated == ("rho1", "rho2") and orthoglide.mobility == 2
    # the planar point closure has a structurally zero z row
    assert assisted.residual_size == 3 and list(assisted.constraint_rows) == [0, 1]


def test_design_kwargs_regenerate_in_memory():
    r = pkm.load("assisted_pkm", gamma1_deg=60, theta1_deg=30)
    assert r.design.gamma1_deg == pytest.approx(60) and r.design.theta1_deg == pytest.approx(30)
    o = pkm.load("orthoglide_2dof", gamma1_deg=50)
    assert o.design.table is False and o.actuated == ("rho1", "rho2")
    with pytest.raises(DesignError):
        pkm.load("assisted_pkm", gamma1_deg=95)
    with pytest.raises(PkmError, match="unknown design option"):
        pkm.load("assisted_pkm", gamma=3)


def test_sidecar_found_beside_urdf(tmp_path):
    src = asset_path("assisted_pkm")
    (tmp_path / "m.urdf").write_text(src.read_text())
    serial = pkm.load(tmp_path / "m.urdf")
    assert serial.constraint_models == () and serial.mobility == serial.model.nv == 5
    assert serial.actuated == ("rho1", "joint_A", "rho2", "joint_B", "rho3")
    (tmp_path / "m.closures.yaml").write_text(src.with_name("assisted_pkm.closures.yaml").read_text())
    closed = pkm.load(str(tmp_path / "m.urdf"))
    assert closed.mobility == 3


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(PkmError, match="no URDF file"):
        pkm.load(tmp_path / "none.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>")
    with pytest.raises(ClosureSpecError, match="bad.urdf"):
        pkm.load(bad)
    with pytest.raises(ClosureSpecError, match="does not exist"):
        pkm.load("assisted_pkm", closures=tmp_path / "nope.yaml")
    with pytest.raises(PkmError):
        pkm.load(42)


def _erd_share() -> Path:
    return Path(str(metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")))


def test_serial_robot_from_example_robot_data():
    pytest.importorskip("pinocchio")
    share = _erd_share()
    urdf = share / "example-robot-data/robots/double_pendulum_description/urdf/double_pendulum.urdf"
    r = pkm.load(urdf, package_dirs=[str(share)])
    assert r.constraint_models == () and r.mobility == r.model.nv
    q = r.forward(np.full(len(r.actuated), 0.3))
    frame = r.model.frames[-1].name
    J = r.jacobian(q, frame=frame, reference="world", rows="full")
    data = r.model.createData()
    pin.computeJointJacobians(r.model, data, q)
    pin.updateFramePlacements(r.model, data)
    Jp = pin.getFrameJacobian(r.model, data, r.model.getFrameId(frame), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(J, Jp, atol=1e-12)


def test_loaded_robot_is_not_changed_by_calls(assisted):
    lo = assisted.lower.copy()
    assisted.forward([0.8, 0.8, 0.0])
    with pytest.raises(ValueError):
        assisted.lower[0] = 5.0
    np.testing.assert_array_equal(assisted.lower, lo)
    assert math.isfinite(assisted.model.upperPositionLimit[0])


def test_multi_dof_actuated_joints_are_refused():
    """A continuous joint is nq = 2 in Pinocchio: refused as an actuated joint, not half-supported."""
    urdf = _erd_share() / "example-robot-data/robots/double_pendulum_description/urdf/double_pendulum_continuous.urdf"
    with pytest.raises(ClosureSpecError, match="nq=2"):
        pkm.load(urdf)
