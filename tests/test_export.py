"""Design export (URDF package, MJCF): CLI, files, round trip, interop, bad input."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import pkm
from pkm.core.task import Task
from pkm.describe.export import export_mjcf, export_urdf


def cli(*args):
    return subprocess.run([sys.executable, "-m", "pkm.cli", *args], capture_output=True, text=True)


def test_urdf_cli_writes_a_description_package(tmp_path):
    r = cli("urdf", "--design", "symmetric", "--length", "0.8", "--rho3-limits", "-0.5", "0.5", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert {p.name for p in tmp_path.iterdir()} == {
        "assisted_pkm.urdf",
        "assisted_pkm.closures.yaml",
        "package.xml",
        ".pkm-outputs.json",
    }
    pk = ET.parse(tmp_path / "package.xml").getroot()
    assert pk.tag == "package" and pk.find("name").text == "assisted_pkm_description"
    robot = pkm.load(tmp_path / "assisted_pkm.urdf")
    assert robot.design.gamma1_deg == pytest.approx(60) and robot.design.length == 0.8
    assert robot.upper[2] == 0.5


def test_no_table_option(tmp_path):
    assert cli("urdf", "--no-table", "--out", str(tmp_path)).returncode == 0
    r = pkm.load(tmp_path / "orthoglide_2dof.urdf")
    assert r.actuated == ("rho1", "rho2")


def test_round_trip_same_kinematics(tmp_path):
    d = pkm.Design.from_degrees(55, 20, 1.1)
    r1 = pkm.load_design(d)
    export_urdf(d, tmp_path / "a")
    r2 = pkm.load(tmp_path / "a" / "assisted_pkm.urdf")
    export_urdf(r2.design, tmp_path / "b")
    r3 = pkm.load(tmp_path / "b" / "assisted_pkm.urdf")
    assert (tmp_path / "a" / "assisted_pkm.urdf").read_text() == (tmp_path / "b" / "assisted_pkm.urdf").read_text()
    # the same default task (point C in the table frame, rows xy: J_op) and the same home
    assert r1.task == r2.task == r3.task == Task("tool", "table", ("x", "y"))
    for r in (r2, r3):
        np.testing.assert_allclose(r.home, r1.home, atol=1e-12)
    for rho in ([0.8, 0.9, 0.1], [1.0, 0.6, -0.4]):
        qs = [r.forward(rho) for r in (r1, r2, r3)]
        for r, q in zip((r2, r3), qs[1:], strict=True):
            np.testing.assert_allclose(q, qs[0], atol=1e-12)
            np.testing.assert_allclose(r.jacobian(q), r1.jacobian(qs[0]), atol=1e-12)


def test_mjcf_in_pinocchio_gives_the_same_J_op(tmp_path):
    d = pkm.Design.from_degrees(60, 30)
    p = export_mjcf(d, tmp_path)
    rm = pkm.load(p)
    ru = pkm.load_design(d)
    assert rm.actuated == ("rho1", "rho2", "rho3") and rm.mobility == 3 and rm.design == d
    for rho in ([0.5774, 0.5774, 0.0], [0.8, 0.7, 0.3], [0.4, 0.9, -0.6]):
        qm, qu = rm.forward(rho), ru.forward(rho)
        np.testing.assert_allclose(rm.jacobian(qm), ru.jacobian(qu), atol=1e-12)


def test_mujoco_simulation_keeps_the_closure(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    d = pkm.Design()
    p = export_mjcf(d, tmp_path)
    m = mujoco.MjModel.from_xml_path(str(p))
    assert m.neq == 1 and m.nu == 3
    data = mujoco.MjData(m)
    robot = pkm.load("assisted_pkm")
    ra, rb = np.array([0.8, 0.9, 0.3]), np.array([1.0, 0.7, -0.2])
    q = robot.forward(ra)
    for j in range(1, robot.model.njoints):
        data.qpos[m.joint(robot.model.names[j]).qposadr[0]] = q[robot.model.joints[j].idx_q]
    mujoco.mj_forward(m, data)
    a, b = m.site("tool_site").id, m.site("C_BC_site").id
    worst, n = 0.0, 4000  # 2 s at 0.5 ms: a smooth move from ra to rb, then hold
    for k in range(n):
        s = min(1.0, k / (n / 2))
        data.ctrl[:] = ra + (rb - ra) * (3 * s * s - 2 * s**3)
        mujoco.mj_step(m, data)
        worst = max(worst, float(np.linalg.norm(data.site_xpos[a] - data.site_xpos[b])))
    print(f"MuJoCo: worst closure error over the run {worst:.3g} m")
    assert worst < 1e-5
    tool = data.site_xpos[a][:2]
    np.testing.assert_allclose(tool, robot.frame_position(robot.forward(rb))[:2], atol=1e-4)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--design", "foo"], "invalid choice"),
        (["--gamma1", "0"], "gamma1"),
        (["--gamma1", "90"], "gamma1"),
        (["--length", "-1"], "L = -1"),
        (["--rho1-limits", "1", "0"], "rho1: lower limit"),
    ],
)
@pytest.mark.parametrize("cmd", ["urdf", "mjcf"])
def test_bad_input_exits_2_no_files(tmp_path, cmd, args, needle):
    out = tmp_path / "o"
    r = cli(cmd, *args, "--out", str(out))
    assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("cmd", ["urdf", "mjcf"])
def test_unwritable_out(tmp_path, cmd):
    f = tmp_path / "file"
    f.write_text("")
    r = cli(cmd, "--out", str(f / "x"))
    assert r.returncode == 2 and "cannot write" in r.stderr


def test_six_d_closure_at_an_explicit_revolute_gives_the_same_J_op(tmp_path):
    """closure='6d': joint C in the tree, a rigid closure (rank 3 of 6 in the plane)."""
    d = pkm.Design.from_degrees(50, 40)
    export_urdf(d, tmp_path, name="six", closure="6d")
    r6 = pkm.load(tmp_path / "six.urdf")
    r3 = pkm.load_design(d)
    assert r6.spec.types == ("6d",) and r6.mobility == 3
    assert r6.constraint_rows.size == 3  # x, y and yaw rows; z, roll, pitch structurally zero
    for rho in ([0.8, 0.9, 0.1], [0.6, 1.1, -0.5]):
        q6 = r6.forward(rho)
        assert np.linalg.norm(r6.constraint_residual(q6)) <= 1e-10
        np.testing.assert_allclose(r6.jacobian(q6), r3.jacobian(r3.forward(rho)), atol=1e-10)


@pytest.mark.parametrize(
    "cmd, names",
    [("urdf", {"assisted_pkm.urdf", "assisted_pkm.closures.yaml", "package.xml"}), ("mjcf", {"assisted_pkm.xml"})],
)
def test_json_lists_the_files_written(tmp_path, cmd, names):
    import json
    from pathlib import Path

    r = cli(cmd, "--out", str(tmp_path / "o"), "--json")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    doc = json.loads(r.stdout)  # the whole of stdout is one JSON object
    assert {Path(f).name for f in doc["files"]} == names
    assert all(Path(f).is_file() for f in doc["files"])
    bad = cli(cmd, "--out", str(tmp_path / "o"), "--length", "-1", "--json")
    assert bad.returncode == 2 and set(json.loads(bad.stdout)) >= {"error", "type"}
