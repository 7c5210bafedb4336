"""MJCF read the way MuJoCo reads it (pkm.core.mjcf): every body where MuJoCo's
mj_kinematics puts it, closures that MuJoCo's own equality residual calls closed,
forward kinematics and Jacobians checked by central differences; each bad file refused
with a message naming it."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

import pkm
from pkm.core import loader as core
from pkm.core.mjcf import q_from_qpos, qpos_from_q
from pkm.errors import ClosureSpecError, PkmError, PkmWarning, UnreachableError

from . import mjcf_fixtures as MF

mujoco = pytest.importorskip("mujoco")


def _load(path, **kw):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*idle motion", category=PkmWarning)
        return pkm.load(path, **kw)


def _compiled(path):
    return mujoco.MjModel.from_xml_path(str(path))


def _placements_agree(robot, m, qpos) -> float:
    """Largest difference (m, and rotation matrix entries) between every MuJoCo body and
    site pose from mj_kinematics at qpos and the robot's frame of that name."""
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    q = q_from_qpos(m, robot.model, qpos)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    worst = 0.0
    for kind, n, xpos, xmat in (
        (pin.FrameType.BODY, m.nbody, d.xpos, d.xmat),
        (pin.FrameType.OP_FRAME, m.nsite, d.site_xpos, d.site_xmat),
    ):
        obj = mujoco.mjtObj.mjOBJ_BODY if kind == pin.FrameType.BODY else mujoco.mjtObj.mjOBJ_SITE
        for i in range(1 if kind == pin.FrameType.BODY else 0, n):
            name = mujoco.mj_id2name(m, obj, i)
            fid = next(k for k, f in enumerate(robot.model.frames) if f.name == name and f.type == kind)
            M = data.oMf[fid]
            worst = max(worst, float(np.abs(M.translation - xpos[i]).max()))
            worst = max(worst, float(np.abs(M.rotation - xmat[i].reshape(3, 3)).max()))
    return worst


def _random_qpos(m, rng) -> np.ndarray:
    qpos = m.qpos0.copy()
    for j in range(m.njnt):
        a = m.jnt_qposadr[j]
        t = m.jnt_type[j]
        if t == mujoco.mjtJoint.mjJNT_FREE:
            qpos[a : a + 3] = rng.uniform(-1, 1, 3)
            qv = rng.normal(size=4)
            qpos[a + 3 : a + 7] = qv / np.linalg.norm(qv)
        elif t == mujoco.mjtJoint.mjJNT_BALL:
            qv = rng.normal(size=4)
            qpos[a : a + 4] = qv / np.linalg.norm(qv)
        else:
            qpos[a] = rng.uniform(-1.5, 1.5)
    return qpos


def _effector(name: str) -> str:
    return "rod_end" if name == "sites_weld" else "coupler_end"


@pytest.mark.parametrize("name", sorted(MF.MJCF))
def test_every_body_is_where_mujoco_puts_it(tmp_path, name):
    p = MF.write(tmp_path, name)
    r = _load(p)
    m = _compiled(p)
    rng = np.random.default_rng(7)
    for qpos in (m.qpos0.copy(), _random_qpos(m, rng), _random_qpos(m, rng)):
        assert _placements_agree(r, m, qpos) <= 1e-12
    # the conversion both ways is exact
    q = q_from_qpos(m, r.model, _random_qpos(m, rng))
    np.testing.assert_array_equal(q_from_qpos(m, r.model, qpos_from_q(m, r.model, q)), q)


@pytest.mark.parametrize("name", sorted(MF.MJCF))
def test_forward_closes_as_mujoco_sees_it_and_the_jacobian_is_its_derivative(tmp_path, name):
    p = MF.write(tmp_path, name)
    r = _load(p)
    m = _compiled(p)
    assert r.actuated == ("crank",) and r.mobility_info.closed
    d = mujoco.MjData(m)
    eff = _effector(name)
    for a in (0.05, -0.2):
        q = r.forward([a])
        assert np.linalg.norm(r.constraint_residual(q)) <= 1e-10
        # MuJoCo's own equality residual at the same configuration (an independent closure test)
        d.qpos[:] = qpos_from_q(m, r.model, q)
        mujoco.mj_forward(m, d)
        eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert eq.sum() == sum(3 if t == mujoco.mjtEq.mjEQ_CONNECT else 6 for t in m.eq_type)
        assert np.abs(d.efc_pos[eq]).max() <= 1e-9
        # the effector Jacobian equals central differences of forward (seeded at q: the same branch)
        J = r.jacobian(q, frame=eff, reference="world", rows="xyz")
        h = 1e-5
        plus = r.frame_position(r.forward([a + h], seed=q), eff)
        minus = r.frame_position(r.forward([a - h], seed=q), eff)
        np.testing.assert_allclose(J[:, 0], (plus - minus) / (2 * h), atol=1e-6)
        assert np.abs(J).max() > 1e-2  # the effector moves: a real comparison


def test_what_pinocchios_parser_dropped_is_read(tmp_path):
    """The cases of the issue, by number: a hinge pos from a class of the second default
    block, the pose of a jointless root and a second top-level body, <include>, <frame>."""
    r = _load(MF.write(tmp_path, "static_root"))
    f = r.model.frames[r.frame_id("stand")]
    assert f.parentJoint == 0
    np.testing.assert_allclose(f.placement.translation, [1, 3, 3])
    assert r.model.existFrame("table_mark")
    r2 = _load(MF.write(tmp_path, "defaults"))
    jm = r2.model.joints[r2.model.getJointId("crank")]
    np.testing.assert_allclose(jm.extract().axis, [0, 0, -1])  # from class "pinned" (not "spin"'s x)
    # the joint sits at pos 0.03 0.02 0.01 of its body: its frame, at q = 0, is there
    data = r2.model.createData()
    pin.framesForwardKinematics(r2.model, data, pin.neutral(r2.model))
    jf = next(k for k, fr in enumerate(r2.model.frames) if fr.name == "crank" and fr.type == pin.FrameType.JOINT)
    np.testing.assert_allclose(data.oMf[jf].translation, [0.13, 0.22, 0.31], atol=1e-15)
    for name in ("include", "frame"):
        rr = _load(MF.write(tmp_path / name, name))
        assert rr.model.existFrame("coupler_end") and len(rr.constraint_models) == 1


def test_limited_false_and_ranges_in_degrees(tmp_path):
    text = MF.STATIC_ROOT.replace(
        '<joint name="c1" type="hinge" axis="0 0 1"/>', '<joint name="c1" type="hinge" axis="0 0 1" range="-30 45"/>'
    ).replace(
        '<joint name="rocker" type="hinge" axis="0 0 1"/>',
        '<joint name="rocker" type="hinge" axis="0 0 1" range="-10 10" limited="false"/>',
    )
    p = tmp_path / "lim.xml"
    p.write_text(text)
    r = _load(p)
    m = r.model
    i = m.joints[m.getJointId("c1")].idx_q
    np.testing.assert_allclose([m.lowerPositionLimit[i], m.upperPositionLimit[i]], np.radians([-30, 45]))
    k = m.joints[m.getJointId("rocker")].idx_q
    assert (m.lowerPositionLimit[k], m.upperPositionLimit[k]) == (-np.inf, np.inf)


@pytest.mark.parametrize(
    "include, match",
    [
        ("missing.xml", "Error opening file 'missing.xml'"),
        ("self.xml", "already included"),
        ("/dev/zero", "Empty file '/dev/zero'"),
    ],
)
def test_bad_includes_are_refused_as_mujoco_refuses_them(tmp_path, include, match):
    p = tmp_path / "self.xml"
    p.write_text(f'<mujoco><include file="{include}"/><worldbody/></mujoco>')
    with pytest.raises(ClosureSpecError, match=f"self.xml: MuJoCo cannot compile this MJCF: .*{match}"):
        core.load(p)


@pytest.mark.parametrize(
    "eq, match",
    [
        ('<joint joint1="rocker" joint2="crank"/>', "mimic joints are not supported"),
        ('<tendon tendon1="t1" tendon2="t2"/>', r"<equality><tendon> .* couples two tendons"),
    ],
)
def test_couplings_are_refused_never_ignored(tmp_path, eq, match):
    tendons = (
        '<tendon><fixed name="t1"><joint joint="crank" coef="1"/></fixed>'
        '<fixed name="t2"><joint joint="rocker" coef="1"/></fixed></tendon>'
    )
    text = MF.STATIC_ROOT.replace("</equality>", eq + "</equality>").replace("<actuator>", tendons + "<actuator>")
    p = tmp_path / "couple.xml"
    p.write_text(text)
    with pytest.raises(ClosureSpecError, match=match):
        core.load(p)


def test_compile_errors_are_closure_spec_errors_naming_the_file(tmp_path):
    p = tmp_path / "bad.xml"
    p.write_text(MF.STATIC_ROOT.replace('body2="rocker"', 'body2="nope"'))
    with pytest.raises(ClosureSpecError, match=r"bad.xml: <equality><connect> attribute 'body2' names no body"):
        core.load(p)  # checked before MuJoCo
    # included files are MuJoCo's to check: a closure naming a body of an included file loads ...
    q = MF.write(tmp_path, "include")
    assert len(_load(q).constraint_models) == 1
    # ... and one naming no body is MuJoCo's compile error, naming the main file
    (tmp_path / "parts" / "closure.xml").write_text(MF.INCLUDE_PARTS["parts/closure.xml"].replace("rocker", "nope"))
    with pytest.raises(ClosureSpecError, match=r"include.xml: MuJoCo cannot compile this MJCF: .*nope"):
        core.load(q)


def test_actuator_on_a_tendon_is_refused_unless_actuated_is_given(tmp_path):
    text = MF.STATIC_ROOT.replace(
        "<actuator>",
        '<tendon><fixed name="t1"><joint joint="crank" coef="1"/></fixed></tendon><actuator><motor tendon="t1"/>',
    )
    p = tmp_path / "tendon.xml"
    p.write_text(text)
    with pytest.raises(ClosureSpecError, match="drives a tendon, not a joint.*actuated="):
        core.load(p)
    assert _load(p, actuated=["crank"]).actuated == ("crank",)


def test_spring_held_outside_its_range_is_named(tmp_path):
    text = MF.STATIC_ROOT.replace(
        '<joint name="rocker" type="hinge" axis="0 0 1"/>',
        '<joint name="rocker" type="hinge" axis="0 0 1" range="-10 10" stiffness="5" springref="40"/>',
    )
    p = tmp_path / "spring.xml"
    p.write_text(text)
    with pytest.raises(
        ClosureSpecError,
        match=r"spring joint 'rocker' would be held at its springref 40 deg, outside its range "
        r"\[-10, 10\] deg; pass free=\['rocker'\]",
    ):
        core.load(p)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _load(p, free=["rocker"]).mobility == 1


def test_dependent_actuators_name_the_held_springs(tmp_path):
    """A spring locked inside its range that freezes the loop: the mobility error names it."""
    text = MF.STATIC_ROOT.replace(
        '<joint name="rocker" type="hinge" axis="0 0 1"/>',
        '<joint name="rocker" type="hinge" axis="0 0 1" range="-10 10" stiffness="5" springref="0"/>',
    )
    p = tmp_path / "spring0.xml"
    p.write_text(text)
    with pytest.raises(
        ClosureSpecError,
        match=r"crank cannot move independently.*1 spring joint\(s\) .* held at their springref: "
        r"rocker at 0 deg \(range \[-10, 10\]\)",
    ):
        core.load(p)


def test_mjcf_without_mujoco_says_which_extra(tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def no_mujoco(name, *a, **k):
        if name == "mujoco":
            raise ImportError("no mujoco")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_mujoco)
    with pytest.raises(PkmError, match=r"needs MuJoCo: pip install 'pkm-kinematics\[mjcf\]'"):
        core.load(MF.write(tmp_path, "frame"))


def test_unclosable_weld_loads_and_forward_refuses(tmp_path):
    """A weld whose relpose no configuration meets (the slider's rotation is locked to a
    rotated pose): a warning naming it, then UnreachableError."""
    text = MF.SITES_WELD.replace('relpose="0 0.22 0 1 0 0 0"', 'relpose="0 0.22 0 0.9 0.3 0 0"')
    p = tmp_path / "open.xml"
    p.write_text(text)
    with pytest.warns(PkmWarning, match=r"do not close.*closure\(s\) mount=slider stay open"):
        r = _load(p)
    assert not r.mobility_info.closed and r.mobility_info.open_closures == ("mount=slider",)
    with pytest.raises(UnreachableError):
        r.forward([0.1])


def test_cli_actuated_and_free_reach_the_loader(tmp_path, capsys):
    """``--actuated`` replaces the file's actuators, ``--free`` leaves a spring free: the
    MJCF with a spring outside its range is analysed from the command line."""
    import json

    from pkm.cli import main

    text = MF.STATIC_ROOT.replace(
        '<joint name="rocker" type="hinge" axis="0 0 1"/>',
        '<joint name="rocker" type="hinge" axis="0 0 1" range="-10 10" stiffness="5" springref="40"/>',
    )
    p = tmp_path / "spring.xml"
    p.write_text(text)
    out = tmp_path / "res"
    common = ["--frame", "coupler_end", "--rows", "xyz", "--grid", "5", "--quiet", "--json"]
    assert main(["analyze", str(p), *common, "--bounds", "crank", "-0.2", "0.2", "--out", str(out)]) != 0
    assert "spring joint 'rocker' would be held" in json.loads(capsys.readouterr().out)["error"]
    assert (
        main(["analyze", str(p), *common, "--free", "rocker", "--bounds", "crank", "-0.2", "0.2", "--out", str(out)])
        == 0
    )
    assert json.loads(capsys.readouterr().out)["robot"] == "fixture"
    # bounds of c1 apply only when --actuated makes c1 the actuated joint
    args = ["analyze", str(p), *common, "--free", "rocker", "--bounds", "c1", "-0.2", "0.2"]
    assert main([*args, "--out", str(tmp_path / "r2")]) != 0
    capsys.readouterr()
    assert main([*args, "--actuated", "c1", "--out", str(tmp_path / "r3")]) == 0
    assert json.loads(capsys.readouterr().out)["actuated_units"] == ["rad"]


def test_mujoco_is_the_mjcf_extra_and_a_test_dependency():
    from pathlib import Path

    import tomllib

    extras = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    for extra in ("mjcf", "test"):
        assert any(r.replace(" ", "").startswith("mujoco>=3.2") for r in extras[extra]), extra


def test_missing_mesh_files_do_not_stop_the_kinematics(tmp_path):
    text = MF.STATIC_ROOT.replace(
        "<worldbody>", '<asset><mesh name="shell" file="absent.stl"/></asset><worldbody>'
    ).replace(
        '<site name="coupler_end" pos="0.5 0 0"/>',
        '<site name="coupler_end" pos="0.5 0 0"/><geom type="mesh" mesh="shell"/>',
    )
    p = tmp_path / "meshes.xml"
    p.write_text(text)
    with pytest.warns(PkmWarning, match=r"cannot read its meshes .*absent.stl.*replaced by small spheres"):
        r = _load(p)
    ref = _load(MF.write(tmp_path, "static_root"))
    np.testing.assert_allclose(r.forward([0.1]), ref.forward([0.1]), atol=1e-12)


_KEY_I = '<inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-3"/>'


def _keyed_fourbar(before: str = "", head: str = "", key: str = "") -> str:
    """A four-bar with a keyframe (qpos in MuJoCo's order: the bodies of ``before`` first)."""
    return f"""<mujoco model="keyed">{head}<worldbody>{before}<body name="base">{_KEY_I}
      <body name="crank"><joint name="j_crank" type="hinge" axis="0 0 1" range="-60 60"/>{_KEY_I}
        <body name="coupler" pos="0.2 0 0"><joint name="j_coupler" type="hinge" axis="0 0 1"/>{_KEY_I}</body>
      </body>
      <body name="rocker" pos="0.6 0 0"><joint name="j_rocker" type="hinge" axis="0 0 1"/>{_KEY_I}</body>
    </body></worldbody>
    <equality><connect body1="coupler" body2="rocker" anchor="0.3 0.4 0"/></equality>
    <actuator><motor joint="j_crank"/></actuator>{key}</mujoco>"""


@pytest.mark.parametrize(
    "xml, parts",
    [
        # a key shorter than qpos: MuJoCo fills the rest with qpos0
        (_keyed_fourbar(key='<keyframe><key name="home" qpos="0.3"/></keyframe>'), None),
        # the key in an included file
        (
            _keyed_fourbar(key='<include file="keys.xml"/>'),
            '<mujoco><keyframe><key name="home" qpos="0.3 0 0"/></keyframe></mujoco>',
        ),
        # a ball joint (4 qpos entries) whose type comes from a default class, before the crank
        (
            _keyed_fourbar(
                before=f'<body name="ball" pos="0 0 -1"><joint name="b" class="ball"/>{_KEY_I}</body>',
                head='<default><default class="ball"><joint type="ball"/></default></default>',
                key='<keyframe><key name="home" qpos="1 0 0 0 0.3 0 0"/></keyframe>',
            ),
            None,
        ),
    ],
)
def test_the_home_keyframe_is_read_as_mujoco_compiles_it(tmp_path, xml, parts):
    p = tmp_path / "m.xml"
    p.write_text(xml)
    if parts:
        (tmp_path / "keys.xml").write_text(parts)
    m = mujoco.MjModel.from_xml_path(str(p))  # the reference: MuJoCo's own key_qpos
    want = m.key_qpos[0, m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "j_crank")]]
    assert want == 0.3
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*under-actuated", category=PkmWarning)  # the ball joint
        robot = _load(p)
    assert robot.actuated_values(robot.home) == pytest.approx([want], abs=1e-15)
    assert np.abs(robot.constraint_residual(robot.home)).max() <= 1e-10


@pytest.mark.parametrize("value", ["9", "nan"])
def test_a_home_keyframe_outside_the_limits_is_ignored_with_a_warning(tmp_path, value):
    p = tmp_path / "m.xml"
    p.write_text(_keyed_fourbar(key=f'<keyframe><key name="home" qpos="{value} 0 0"/></keyframe>'))
    with pytest.warns(PkmWarning) as said:
        robot = core.load(p)
    msgs = [str(w.message) for w in said]
    assert any("keyframe 'home' ignored" in m for m in msgs), msgs
    assert robot.actuated_values(robot.home) == pytest.approx([0.0], abs=1e-15)  # the loader's midpoint
    # MuJoCo's own warning is the package's, naming the file (not appended to ./MUJOCO_LOG.TXT)
    assert any(m.startswith(f"{p}: MuJoCo warns: XML contains a 'NaN'") for m in msgs) == (value == "nan"), msgs


def test_mujoco_warnings_leave_no_log_file_in_the_current_folder(tmp_path, monkeypatch):
    p = tmp_path / "m.xml"
    p.write_text(_keyed_fourbar(key='<keyframe><key name="home" qpos="nan 0 0"/></keyframe>'))
    run = tmp_path / "cwd"
    run.mkdir()
    monkeypatch.chdir(run)
    with pytest.warns(PkmWarning, match="MuJoCo warns"), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*keyframe 'home' ignored")
        core.load(p)
    assert list(run.iterdir()) == []


def test_a_sidecars_effector_reference_and_home_apply_to_an_mjcf(tmp_path):
    p = tmp_path / "m.xml"
    p.write_text(_keyed_fourbar().replace('<actuator><motor joint="j_crank"/></actuator>', ""))
    side = {"closed_loop": [], "type": [], "name_mot": ["j_crank"], "effector": "coupler", "reference": "base"}
    side["home"] = [0.3]
    robot = _load(p, closures=side)
    assert (robot.task.frame, robot.task.reference) == ("coupler", "base")
    assert robot.actuated_values(robot.home) == pytest.approx([0.3], abs=1e-15)
