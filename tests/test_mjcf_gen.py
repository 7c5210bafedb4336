"""MJCF writer: rotations, structure, and the same kinematics as the URDF (MuJoCo's own FK)."""

import math

import numpy as np
import pinocchio as pin
import pytest

import pkm
from pkm.describe.mjcf_gen import mjcf_text, rpy_to_quat


@pytest.mark.parametrize("rpy", [(0, 0, 0), (0, 0, math.pi), (0.3, -0.2, 1.1), (1.0, 0.5, -2.0)])
def test_rpy_to_quat_matches_pinocchio(rpy):
    w, x, y, z = rpy_to_quat(*rpy)
    R = pin.Quaternion(w, x, y, z).toRotationMatrix()
    np.testing.assert_allclose(R, pin.rpy.rpyToMatrix(*rpy), atol=1e-12)


def test_mujoco_forward_kinematics_equals_pinocchio(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    d = pkm.Design.from_degrees(55, 30)
    p = tmp_path / "m.xml"
    p.write_text(mjcf_text(d))
    m = mujoco.MjModel.from_xml_path(str(p))
    data = mujoco.MjData(m)
    robot = pkm.load_design(d)
    q = robot.forward([0.7, 0.9, 0.4])
    for j in range(1, robot.model.njoints):
        data.qpos[m.joint(robot.model.names[j]).qposadr[0]] = q[robot.model.joints[j].idx_q]
    mujoco.mj_forward(m, data)
    pd = robot.model.createData()
    pin.framesForwardKinematics(robot.model, pd, q)
    for body in ("slider1", "link_AC", "tool", "C_BC", "table"):
        np.testing.assert_allclose(
            data.xpos[m.body(body).id], pd.oMf[robot.model.getFrameId(body)].translation, atol=1e-12
        )
    np.testing.assert_allclose(
        data.site_xpos[m.site("tool_site").id], data.site_xpos[m.site("C_BC_site").id], atol=1e-10
    )


def test_one_root_body_and_the_closure():
    import xml.etree.ElementTree as ET

    root = ET.fromstring(mjcf_text(pkm.Design()))
    assert len(root.find("worldbody").findall("body")) == 1
    c = root.find("equality").find("connect")
    assert (c.get("site1"), c.get("site2")) == ("tool_site", "C_BC_site")
    assert [a.get("joint") for a in root.find("actuator")] == ["rho1", "rho2", "rho3"]
