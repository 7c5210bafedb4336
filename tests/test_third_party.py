"""The generic machinery on robots this project did not write (example-robot-data 6.x, data only)."""

import math
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pkm

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _share() -> Path:
    return Path(str(metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")))


def _robots() -> Path:
    return _share() / "example-robot-data" / "robots"


def _pin_frame_jacobian(robot, q, frame):
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    return pin.getFrameJacobian(robot.model, data, robot.model.getFrameId(frame), LWA)


@pytest.mark.parametrize(
    "rel, frame",
    [
        ("asr_twodof_description/urdf/TwoDofs.urdf", "EE"),
        ("double_pendulum_description/urdf/double_pendulum.urdf", None),
        ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    ],
)
def test_serial_jacobian_equals_pinocchio(rel, frame):
    robot = pkm.load(_robots() / rel, package_dirs=[str(_share())])
    assert robot.constraint_models == () and robot.mobility == robot.model.nv
    frame = frame or robot.model.frames[-1].name
    rng = np.random.default_rng(8)
    for _ in range(10):
        a = rng.uniform(-2, 2, len(robot.actuated))
        q = robot.forward(a)
        for rows, sl in (("full", slice(0, 6)), ("xyz", slice(0, 3)), ("xy", slice(0, 2))):
            np.testing.assert_allclose(
                robot.jacobian(q, frame=frame, reference="world", rows=rows),
                _pin_frame_jacobian(robot, q, frame)[sl],
                atol=1e-12,
            )


def test_planar_2r_kappa_equals_the_analytic_formula():
    robot = pkm.load(_robots() / "asr_twodof_description/urdf/TwoDofs.urdf")
    m = robot.model
    # link lengths read off the model: J2's offset from J1's axis, EE's offset from J2's axis (both about z)
    a1 = float(np.linalg.norm(m.jointPlacements[2].translation[:2]))
    a2 = float(np.linalg.norm(m.frames[m.getFrameId("EE")].placement.translation[:2]))
    assert a1 == pytest.approx(0.089) and a2 == pytest.approx(0.122)
    for t2 in np.linspace(-3.0, 3.0, 25):
        if abs(math.sin(t2)) < 1e-3:
            continue
        q = robot.forward([0.4, t2])
        J = robot.jacobian(q, frame="EE", reference="world", rows="xy")
        det = a1 * a2 * abs(math.sin(t2))
        tr = a1**2 + 2 * a2**2 + 2 * a1 * a2 * math.cos(t2)
        k_analytic = (tr + math.sqrt(tr * tr - 4 * det * det)) / (2 * det)
        assert pkm.kappa(J) == pytest.approx(k_analytic, rel=1e-9)


def test_mujoco_loads_the_bundled_urdf_trees(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    from pkm.describe.assets import asset_dir

    for name in ("assisted_pkm", "orthoglide_2dof", "fivebar"):
        m = mujoco.MjModel.from_xml_path(str(asset_dir() / f"{name}.urdf"))
        robot = pkm.load(name)
        assert m.njnt == sum(1 for j in range(1, robot.model.njoints))
        names = {m.joint(i).name for i in range(m.njnt)}
        assert names == {robot.model.names[j] for j in range(1, robot.model.njoints)}
