"""Any robot written as MJCF / URDF (``pkm-kinematics mjcf ROBOT``, pkm.describe.from_robot): MuJoCo
holds the closures at the closed configuration, and the files load back in pkm with the same
kinematics (frame placements, closed configurations, effector Jacobians), checked against the
robots' analytic models (the biglide of examples/, the Delta of tests/tool_fixtures.py)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

import pkm
from pkm.core.robot import ClosedLoopRobot
from pkm.core.task import Task
from pkm.describe.export import export_robot_mjcf, export_robot_urdf
from pkm.describe.fivebar import FiveBar
from pkm.describe.from_robot import describe_robot

from . import tool_fixtures as fx

ROOT = Path(__file__).resolve().parents[1]
BIGLIDE = ROOT / "examples" / "biglide.urdf"
SHARED = ROOT.parent / "shared" / "robots"


def _biglide_analytic():
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import biglide
    finally:
        sys.path.pop(0)
    return biglide


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "pkm.cli", *args], capture_output=True, text=True, timeout=300, cwd=cwd
    )


@pytest.fixture
def delta_urdf(tmp_path):
    return fx.write(tmp_path, "delta", fx.delta())


def _q_in(src, q, dst) -> np.ndarray:
    """The configuration q of robot ``src`` as a configuration of ``dst`` (joints matched by name)."""
    out = pin.neutral(dst.model)
    for j in range(1, src.model.njoints):
        name = src.model.names[j]
        a, b = src.model.joints[j], dst.model.joints[dst.model.getJointId(name)]
        qa = q[a.idx_q : a.idx_q + a.nq]
        if a.nq == b.nq:
            out[b.idx_q : b.idx_q + b.nq] = qa
        elif (a.nq, b.nq) == (2, 1):  # continuous (cos, sin) -> angle
            out[b.idx_q] = math.atan2(qa[1], qa[0])
        else:
            raise AssertionError(f"joint {name}: nq {a.nq} vs {b.nq}")
    return out


def _mujoco_qpos(m, robot, q) -> np.ndarray:
    qpos = np.zeros(m.nq)
    for j in range(1, robot.model.njoints):
        jm = robot.model.joints[j]
        adr = m.joint(robot.model.names[j]).qposadr[0]
        if jm.nq == 1:
            qpos[adr] = q[jm.idx_q]
        elif jm.nq == 4:  # ball: Pinocchio (x, y, z, w), MuJoCo (w, x, y, z)
            x, y, z, w = q[jm.idx_q : jm.idx_q + 4]
            qpos[adr : adr + 4] = (w, x, y, z)
        else:
            raise AssertionError(jm.shortname())
    return qpos


def _equality_violation(path: Path, robot, q) -> float:
    """Largest |equality constraint row| of MuJoCo at qpos = q after mj_forward."""
    mujoco = pytest.importorskip("mujoco")
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.neq == len(robot.constraint_models) and m.nu == len(robot.actuated)
    data = mujoco.MjData(m)
    data.qpos[:] = _mujoco_qpos(m, robot, q)
    mujoco.mj_forward(m, data)
    rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert rows.sum() == sum(3 if isinstance(c, pin.PointAnchorConstraintModel) else 6 for c in robot.constraint_models)
    return float(np.abs(data.efc_pos[: data.nefc][rows]).max())


def _same_frames(a, b, q_a) -> None:
    """Every frame of a's bodies sits where b's frame of the same name does (open-chain FK)."""
    da, db = a.model.createData(), b.model.createData()
    q_b = _q_in(a, q_a, b)
    pin.framesForwardKinematics(a.model, da, q_a)
    pin.framesForwardKinematics(b.model, db, q_b)
    checked = 0
    for i, f in enumerate(a.model.frames):
        if f.type == pin.FrameType.BODY and b.model.existFrame(f.name):
            k = b.frame_id(f.name)
            np.testing.assert_allclose(db.oMf[k].homogeneous, da.oMf[i].homogeneous, atol=1e-12, err_msg=f.name)
            checked += 1
    assert checked >= a.model.njoints - 1


def test_biglide_mjcf_holds_the_closure_and_loads_back_with_the_same_jacobian(tmp_path):
    biglide = _biglide_analytic()
    r = cli("mjcf", str(BIGLIDE), "--out", str(tmp_path / "mj"))
    assert r.returncode == 0, r.stderr
    path = tmp_path / "mj" / "biglide.xml"
    assert r.stdout.strip() == str(path)
    robot = pkm.load(BIGLIDE)
    back = pkm.load(path)
    assert back.actuated == robot.actuated and back.mobility == 2
    assert len(back.constraint_models) == 1
    for rho in ([0.0, 0.0], [0.1, -0.05], [-0.12, 0.14]):
        q = robot.forward(rho)
        # the closed configuration is the analytic one (independent of pkm)
        np.testing.assert_allclose(
            robot.frame_position(q, "tool", "world")[:2], biglide.analytic_tool(*rho), atol=1e-12
        )
        assert _equality_violation(path, robot, q) <= 1e-8
        qb = back.forward(rho, seed=_q_in(robot, q, back))
        np.testing.assert_allclose(qb, _q_in(robot, q, back), atol=1e-10)
        Jb = back.jacobian(qb, frame="tool", reference="world", rows="xy")
        np.testing.assert_allclose(Jb, biglide.analytic_jacobian(*rho), atol=1e-8)
        np.testing.assert_allclose(Jb, robot.jacobian(q, frame="tool", reference="world", rows="xy"), atol=1e-8)
        _same_frames(robot, back, q)


def test_delta_mjcf_holds_both_closures_and_loads_back_with_the_same_jacobian(tmp_path, delta_urdf):
    r = cli("mjcf", str(delta_urdf), "--out", str(tmp_path / "mj"), "--json")
    assert r.returncode == 0, r.stderr
    path = tmp_path / "mj" / "delta.xml"
    robot = pkm.load(delta_urdf)
    back = pkm.load(path)
    assert back.actuated == ("q1", "q2", "q3") and back.mobility == 3 and len(back.constraint_models) == 2
    for qa in ([0.0, 0.0, 0.0], [0.2, -0.1, 0.3], [0.5, 0.4, -0.2]):
        q = robot.forward(qa)
        np.testing.assert_allclose(robot.frame_position(q, "effector", "world"), fx.delta_forward(qa), atol=1e-12)
        assert _equality_violation(path, robot, q) <= 1e-8
        qb = back.forward(qa, seed=_q_in(robot, q, back))
        Jb = back.jacobian(qb, frame="effector", reference="world", rows="xyz")
        np.testing.assert_allclose(Jb, fx.delta_jacobian(qa), atol=1e-8)
        np.testing.assert_allclose(Jb, robot.jacobian(q, frame="effector", reference="world", rows="xyz"), atol=1e-8)
        _same_frames(robot, back, q)


def test_the_urdf_written_from_a_robot_loads_back_the_same(tmp_path, delta_urdf):
    robot = pkm.load(delta_urdf)
    paths = export_robot_urdf(robot, tmp_path / "u")
    assert [p.name for p in paths] == ["delta.urdf", "delta.closures.yaml"]
    check = Path(sys.executable).parent / "check_urdf"
    if check.is_file():
        assert subprocess.run([str(check), str(paths[0])], capture_output=True).returncode == 0
    back = pkm.load(paths[0])
    assert back.actuated == robot.actuated and back.spec.pairs == robot.spec.pairs
    # the default task and home the loader derived (rows from the motion at home) are the same
    assert back.task == robot.task
    np.testing.assert_allclose(back.home, _q_in(robot, robot.home, back), atol=1e-12)
    q = robot.forward([0.3, -0.2, 0.1])
    _same_frames(robot, back, q)
    np.testing.assert_allclose(back.constraint_residual(_q_in(robot, q, back)), 0, atol=1e-12)
    # the shapes survive: one per visual of the fixture, in the same link
    src = describe_robot(robot)
    again = describe_robot(back)
    assert [(lk.name, len(lk.shapes)) for lk in again.links] == [(lk.name, len(lk.shapes)) for lk in src.links]


def test_the_paper_machine_through_the_generic_writer_keeps_j_op(tmp_path):
    robot = pkm.load("assisted_pkm")
    path = export_robot_mjcf(robot, tmp_path)
    back = pkm.load(path)
    for rho in ([0.8, 0.9, 0.1], [1.0, 0.6, -0.4]):
        q = robot.forward(rho)
        qb = back.forward(rho, seed=_q_in(robot, q, back))
        np.testing.assert_allclose(
            back.jacobian(qb, frame="tool", reference="table"),
            robot.jacobian(q, frame="tool", reference="table"),
            atol=1e-10,
        )
        assert _equality_violation(path, robot, q) <= 1e-8


def test_the_paper_machine_through_the_generic_urdf_writer_keeps_its_task_and_home(tmp_path):
    """The paper's machine written by the writer of any robot (no ``design`` key: it loads back as a
    plain robot) keeps its task, point C in the table frame with rows xy, and its home: the default
    Jacobian of the file at home is J_op of the closed form (eq. 13) at home's pose angles."""
    from pkm.paper import closed_form as cf

    robot = pkm.load("assisted_pkm")
    back = pkm.load(export_robot_urdf(robot, tmp_path)[0])
    assert type(back) is ClosedLoopRobot
    assert back.task == robot.task == Task("tool", "table", ("x", "y"))
    np.testing.assert_allclose(back.home, _q_in(robot, robot.home, back), atol=1e-12)
    g2, g3 = robot.pose_angles(robot.home)
    J = cf.J_op(robot.design.gamma1, g2, g3)
    np.testing.assert_allclose(back.jacobian(back.home), J, atol=1e-10)
    np.testing.assert_allclose(robot.jacobian(robot.home), J, atol=1e-10)


FIVEBAR_SIDE = {"closed_loop": [["tool", "tip_2"]], "type": ["3d"], "name_mot": ["q1", "q2"]}


@pytest.mark.parametrize("reference", ["base_link", "prox_1"])
def test_a_user_robots_task_and_home_survive_the_urdf_export(tmp_path, reference):
    """A five-bar whose sidecar declares its task (tool in ``reference``, rows y then x) and its home
    (q = 1.9, 1.2 rad, not the loader's midpoint 0, 0): the file written loads back with the same
    ``robot.task``, the same home and the same default Jacobian (for ``base_link``, at the world's
    origin, the analytic five-bar's J with its rows swapped)."""
    from pkm.describe.fivebar import fivebar_urdf_text

    side = {**FIVEBAR_SIDE, "effector": "tool", "reference": reference, "rows": "y,x", "home": [1.9, 1.2]}
    robot = pkm.load(fivebar_urdf_text(), closures=side)
    assert robot.task == Task("tool", reference, ("y", "x"))
    paths = export_robot_urdf(robot, tmp_path)
    back = pkm.load(paths[0])
    assert back.task == robot.task
    np.testing.assert_allclose(back.actuated_values(back.home), [1.9, 1.2], atol=0)
    np.testing.assert_allclose(back.home, _q_in(robot, robot.home, back), atol=1e-12)
    np.testing.assert_allclose(back.jacobian(back.home), robot.jacobian(robot.home), atol=1e-12)
    if reference == "base_link":
        fb = FiveBar()
        J = fb.jacobian(1.9, 1.2, fb.forward(1.9, 1.2))
        np.testing.assert_allclose(back.jacobian(back.home), J[::-1], atol=1e-9)
    # the file states them (the loader would derive another reference, other rows and another home)
    written = yaml.safe_load(paths[1].read_text())
    assert (written["effector"], written["reference"], written["rows"], written["home"]) == (
        "tool",
        reference,
        "y,x",
        [1.9, 1.2],
    )


@pytest.mark.parametrize("which", ["fivebar", "delta", "floating_leg"])
def test_the_mjcf_written_from_a_robot_holds_its_closed_home_as_keyframe(tmp_path, which):
    """The MJCF of any robot has a keyframe ``home``: the robot's closed home, every joint at
    MuJoCo's address for it (read from the compiled model; a free joint at its qpos0), which MuJoCo
    holds closed and pkm reads back as the robot's home: the five-bar whose sidecar declares
    home 1.9, 1.2 rad, the Delta, a floating leg with a ball joint."""
    mujoco = pytest.importorskip("mujoco")
    from pkm.describe.fivebar import fivebar_urdf_text

    from . import closed_fixtures as cf

    if which == "fivebar":
        robot = pkm.load(fivebar_urdf_text(), closures={**FIVEBAR_SIDE, "home": [1.9, 1.2]})
    elif which == "delta":
        robot = pkm.load(fx.write(tmp_path, "delta", fx.delta()))
    else:
        robot = cf.load(tmp_path, "floating_leg_mjcf")
    path = export_robot_mjcf(robot, tmp_path / "mj")
    m = mujoco.MjModel.from_xml_path(str(path))
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    assert k >= 0
    key, want = m.key_qpos[k].copy(), m.qpos0.copy()
    home = robot.home
    for j in range(2 if robot.floating else 1, robot.model.njoints):
        jm, adr = robot.model.joints[j], m.joint(robot.model.names[j]).qposadr[0]
        c = home[jm.idx_q : jm.idx_q + jm.nq]
        want[adr : adr + jm.nq] = c if jm.nq == 1 else (c[3], c[0], c[1], c[2])  # ball: (x, y, z, w) -> (w, ...)
    np.testing.assert_allclose(key, want, atol=1e-15)
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, k)
    mujoco.mj_forward(m, data)
    rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert rows.any() and float(np.abs(data.efc_pos[: data.nefc][rows]).max()) <= 1e-12
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pkm.PkmWarning)  # the floating leg's idle motion
        back = pkm.load(path)
    np.testing.assert_allclose(back.actuated_values(back.home), robot.actuated_values(home), atol=0)
    if which == "fivebar":
        np.testing.assert_allclose(back.actuated_values(back.home), [1.9, 1.2], atol=0)


@pytest.mark.skipif(
    not (SHARED / "robot_delta").is_dir(), reason=f"{SHARED} is absent (CI keeps a copy beside the clone)"
)
@pytest.mark.filterwarnings("ignore:.*idle motion:pkm.errors.PkmWarning")
def test_community_robot_with_meshes_and_6d_closures(tmp_path):
    from .closing import closed_configuration

    folder = SHARED / "robot_delta"
    robot = pkm.load(folder / "robot.urdf")
    path = export_robot_mjcf(robot, tmp_path)
    text = path.read_text()
    assert text.count("<weld ") == 3 and "<mesh " in text
    q = closed_configuration(robot, [0.0, 0.0])
    assert _equality_violation(path, robot, q) <= 1e-8
    back = pkm.load(path)
    assert back.actuated == robot.actuated and back.mobility == robot.mobility
    _same_frames(robot, back, q)


def test_bad_input_is_refused_with_one_line_and_nothing_written(tmp_path):
    out = tmp_path / "o"
    r = cli("mjcf", str(BIGLIDE), "--gamma1", "40", "--out", str(out))
    assert r.returncode == 2 and "--gamma1" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = cli("mjcf", str(tmp_path / "missing.urdf"), "--out", str(out))
    assert r.returncode == 2 and "no URDF file" in r.stderr
    assert not out.exists() or not any(out.iterdir())
    with pytest.raises(pkm.PkmError, match="robot name"):
        export_robot_mjcf(pkm.load(BIGLIDE), out, name="bad name")
    with pytest.raises(pkm.PkmError, match="loaded by pkm.load"):
        export_robot_mjcf("biglide", out)


def test_the_delta_with_a_translating_platform_in_mujoco_and_back(tmp_path):
    """The Delta of tests/parallel_fixtures.py (three closures at the platform, passive slides
    carrying it): MuJoCo holds the closures, pkm reads back the same Jacobian, which inverts the
    derivative of the analytic inverse kinematics (central differences)."""
    from . import parallel_fixtures as pf

    robot = pf.delta_robot(tmp_path / "src")
    path = export_robot_mjcf(robot, tmp_path / "mj")
    back = pkm.load(path)
    assert back.actuated == ("m1", "m2", "m3") and len(back.constraint_models) == 3
    for p in ([0.0, 0.0, -0.5], [0.05, -0.03, -0.55], [-0.08, 0.02, -0.45]):
        theta = pf.delta_ik(p)
        q = robot.forward(theta)
        np.testing.assert_allclose(robot.frame_position(q, "platform", "world"), p, atol=1e-9)
        assert _equality_violation(path, robot, q) <= 1e-8
        qb = back.forward(theta, seed=_q_in(robot, q, back))
        Jb = back.jacobian(qb, frame="platform", reference="world", rows="xyz")
        np.testing.assert_allclose(Jb, robot.jacobian(q, frame="platform", reference="world", rows="xyz"), atol=1e-8)
        h = 1e-6
        dtheta = np.array([(pf.delta_ik(p + h * e) - pf.delta_ik(p - h * e)) / (2 * h) for e in np.eye(3)]).T
        np.testing.assert_allclose(Jb @ dtheta, np.eye(3), atol=1e-6)
        _same_frames(robot, back, q)


def test_urdf_cli_writes_any_robot(tmp_path):
    fb = FiveBar()
    r = cli("urdf", "fivebar", "--out", str(tmp_path / "u"), "--json")
    assert r.returncode == 0, r.stderr
    files = [Path(f).name for f in json.loads(r.stdout)["files"]]
    assert files == ["fivebar.urdf", "fivebar.closures.yaml"]
    back = pkm.load(tmp_path / "u" / "fivebar.urdf")
    q = back.forward([1.9, 1.2])
    np.testing.assert_allclose(back.frame_position(q, "tool", "world")[:2], fb.forward(1.9, 1.2), atol=1e-10)
    np.testing.assert_allclose(
        back.jacobian(q, frame="tool", reference="world", rows="xy"),
        fb.jacobian(1.9, 1.2, fb.forward(1.9, 1.2)),
        atol=1e-9,
    )
