"""joint_name / joint_type conversions (pkm.core.conversions).

Each conversion is checked by forward kinematics of every frame against the same
mechanism written directly in URDF with the converted joints (a ball joint as three
revolutes z, y, x about one point; a U-joint as two revolutes with a massless link
between them; FIXED as a URDF fixed joint), at random configurations.
"""

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

import pkm
from pkm.core.conversions import apply_conversions
from pkm.errors import ClosureSpecError, PkmWarning

RNG = np.random.default_rng(7)

_INERTIA = (
    '<inertial><origin xyz="0.05 0.01 0"/><mass value="{m}"/>'
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>'
)


def _link(name, m=1.0):
    return f'<link name="{name}">{_INERTIA.format(m=m)}</link>' if m else f'<link name="{name}"/>'


def _joint(name, kind, parent, child, xyz="0 0 0", rpy="0 0 0", axis="0 0 1", limit=True):
    lim = '<limit lower="-3" upper="3" effort="1" velocity="1"/>' if limit and kind != "fixed" else ""
    ax = f'<axis xyz="{axis}"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/>{ax}{lim}</joint>'
    )


def _robot(middle: str) -> str:
    """base -j1-> l1 -[middle: joint(s) 'jb' from l1 to l2]-> l2 -j3-> l3, with a fixed
    'tip' link on l3 and a closedloop-named link on l2."""
    return "".join(
        [
            '<robot name="conv">',
            _link("base", 0),
            _link("l1"),
            _link("l2", 2.0),
            _link("l3"),
            _link("tip", 0.5),
            _link("closedloop1_A", 0),
            _link("l4", 0.3),
            _joint("j1", "revolute", "base", "l1", "0 0 0.1", "0 0 0", "0 0 1"),
            middle,
            _joint("j3", "revolute", "l2", "l3", "0.3 0 0", "0 0.2 0", "0 0.6 0.8"),  # unaligned axis
            _joint("j4", "continuous", "l3", "l4", "0.1 0 0", axis="1 0 0", limit=False),  # nq = 2
            _joint("tipj", "fixed", "l3", "tip", "0.2 0.05 0"),
            _joint("cl", "fixed", "l2", "closedloop1_A", "0.1 0.1 0"),
            "</robot>",
        ]
    )


JB = _joint("jb", "revolute", "l1", "l2", "0.4 0 0", "0.3 0 0.1", "1 0 0")
JB_PLACEMENT = 'xyz="0.4 0 0" rpy="0.3 0 0.1"'


def _frames(model, q):
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return {f.name: data.oMf[i].homogeneous.copy() for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}


def _converted(kind):
    model = pin.buildModelFromXML(_robot(JB))
    return model, apply_conversions(model, ["jb"], [kind])


def _q(model, **vals):
    q = pin.neutral(model)
    for name, v in vals.items():
        jm = model.joints[model.getJointId(name)]
        q[jm.idx_q : jm.idx_q + jm.nq] = v
    return q


def test_spherical_matches_three_revolutes_about_one_point():
    _, conv = _converted("SPHERICAL")
    jm = conv.joints[conv.getJointId("jb")]
    assert jm.shortname() == "JointModelSpherical" and (conv.nq, conv.nv) == (8, 6)
    # independent: the ball written as revolutes z, y, x at jb's placement (massless links between)
    middle = "".join(
        [
            _link("m1", 0),
            _link("m2", 0),
            f'<joint name="bz" type="revolute"><parent link="l1"/><child link="m1"/><origin {JB_PLACEMENT}/>'
            '<axis xyz="0 0 1"/><limit lower="-4" upper="4" effort="1" velocity="1"/></joint>',
            _joint("by", "revolute", "m1", "m2", axis="0 1 0", limit=True),
            _joint("bx", "revolute", "m2", "l2", axis="1 0 0", limit=True),
        ]
    )
    ref = pin.buildModelFromXML(_robot(middle))
    for _ in range(10):
        a, b, c, q1, q3 = RNG.uniform(-1.5, 1.5, 5)
        R = pin.utils.rotate("z", a) @ pin.utils.rotate("y", b) @ pin.utils.rotate("x", c)
        quat = pin.Quaternion(R).coeffs()  # x, y, z, w
        j4 = [math.cos(q3 + 1), math.sin(q3 + 1)]
        fa = _frames(conv, _q(conv, j1=q1, jb=quat, j3=q3, j4=j4))
        fb = _frames(ref, _q(ref, j1=q1, bz=a, by=b, bx=c, j3=q3, j4=j4))
        for name in ("l1", "l2", "l3", "l4", "tip", "closedloop1_A"):
            np.testing.assert_allclose(fa[name], fb[name], atol=1e-12, err_msg=name)
    # mass and centre of mass are carried over
    qa, qb = _q(conv, jb=quat), _q(ref, bz=a, by=b, bx=c)
    np.testing.assert_allclose(
        pin.centerOfMass(conv, conv.createData(), qa), pin.centerOfMass(ref, ref.createData(), qb), atol=1e-12
    )


@pytest.mark.parametrize("a, b", [("X", "Y"), ("Z", "X"), ("Y", "Z")])
def test_ujoint_matches_two_revolutes(a, b):
    _, conv = _converted(f"UJOINT_{a}{b}")
    first, second = conv.joints[conv.getJointId(f"jb_{a}")], conv.joints[conv.getJointId("jb")]
    assert first.shortname() == f"JointModelR{a}" and second.shortname() == f"JointModelR{b}"
    assert conv.parents[conv.getJointId("jb")] == conv.getJointId(f"jb_{a}")
    ax = {"X": "1 0 0", "Y": "0 1 0", "Z": "0 0 1"}
    middle = "".join(
        [
            _link("mid", 0),
            f'<joint name="ua" type="revolute"><parent link="l1"/><child link="mid"/><origin {JB_PLACEMENT}/>'
            f'<axis xyz="{ax[a]}"/><limit lower="-4" upper="4" effort="1" velocity="1"/></joint>',
            _joint("ub", "revolute", "mid", "l2", axis=ax[b]),
        ]
    )
    ref = pin.buildModelFromXML(_robot(middle))
    for _ in range(10):
        t1, t2, q1, q3 = RNG.uniform(-1.5, 1.5, 4)
        j4 = [math.cos(q1 - 1), math.sin(q1 - 1)]
        fa = _frames(conv, _q(conv, j1=q1, **{f"jb_{a}": t1, "jb": t2}, j3=q3, j4=j4))
        fb = _frames(ref, _q(ref, j1=q1, ua=t1, ub=t2, j3=q3, j4=j4))
        for name in ("l1", "l2", "l3", "l4", "tip", "closedloop1_A"):
            np.testing.assert_allclose(fa[name], fb[name], atol=1e-12, err_msg=name)
    assert pin.computeTotalMass(conv) == pytest.approx(pin.computeTotalMass(ref))
    # the converted joints have no position limits
    for n in (f"jb_{a}", "jb"):
        i = conv.joints[conv.getJointId(n)].idx_q
        assert conv.lowerPositionLimit[i] == -math.inf and conv.upperPositionLimit[i] == math.inf
    # the other joints keep theirs
    i = conv.joints[conv.getJointId("j1")].idx_q
    assert (conv.lowerPositionLimit[i], conv.upperPositionLimit[i]) == (-3.0, 3.0)


def test_fixed_matches_a_urdf_fixed_joint():
    orig, conv = _converted("FIXED")
    assert not conv.existJointName("jb") and conv.nq == orig.nq - 1
    ref = pin.buildModelFromXML(_robot(_joint("jb", "fixed", "l1", "l2", "0.4 0 0", "0.3 0 0.1")))
    for _ in range(10):
        q1, q3 = RNG.uniform(-1.5, 1.5, 2)
        fa, fb = _frames(conv, _q(conv, j1=q1, j3=q3)), _frames(ref, _q(ref, j1=q1, j3=q3))
        for name in ("l1", "l2", "l3", "l4", "tip", "closedloop1_A"):
            np.testing.assert_allclose(fa[name], fb[name], atol=1e-12, err_msg=name)
        # and the locked joint sits at 0: same frames as the original with jb = 0
        fo = _frames(orig, _q(orig, j1=q1, jb=0.0, j3=q3))
        for name in fa:
            np.testing.assert_allclose(fa[name], fo[name], atol=1e-12, err_msg=name)
    assert pin.computeTotalMass(conv) == pytest.approx(pin.computeTotalMass(orig))


def test_every_frame_survives_with_its_parent_link():
    orig = pin.buildModelFromXML(_robot(JB))
    for kind in ("SPHERICAL", "UJOINT_XY", "FIXED"):
        conv = apply_conversions(orig, ["jb"], [kind])
        names = {f.name for f in conv.frames}
        assert {f.name for f in orig.frames} <= names, kind
        # at the matching configuration (converted joint at identity / 0) all frames coincide
        fo, fc = _frames(orig, pin.neutral(orig)), _frames(conv, pin.neutral(conv))
        for n in fo:
            np.testing.assert_allclose(fc[n], fo[n], atol=1e-12, err_msg=f"{kind} {n}")


def test_unknown_joint_name_warns_naming_it():
    orig = pin.buildModelFromXML(_robot(JB))
    with pytest.warns(PkmWarning, match="no_such_joint"):
        conv = apply_conversions(orig, ["no_such_joint", "jb"], ["SPHERICAL", "FIXED"], "s.yaml")
    assert conv.nq == orig.nq - 1  # the known one is still converted


def test_bad_conversions_are_refused():
    orig = pin.buildModelFromXML(_robot(JB))
    with pytest.raises(ClosureSpecError, match="'tipj' is a fixed joint"):
        apply_conversions(orig, ["tipj"], ["SPHERICAL"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert apply_conversions(orig, ["tipj"], ["FIXED"]).nq == orig.nq  # already fixed: nothing to do


def test_loader_applies_sidecar_conversions_and_closes_nothing_else(tmp_path):
    u = tmp_path / "conv.urdf"
    u.write_text(_robot(JB))
    (tmp_path / "conv.yaml").write_text(
        "closed_loop: [[closedloop1_A, base]]\ntype: ['3d']\nname_mot: [j1]\n"
        "joint_name: [jb]\njoint_type: [SPHERICAL]\n"
    )
    with pytest.warns(PkmWarning, match="do not close"):  # the test closure is not closable: loaded, warned
        r = pkm.core.loader.load(u)
    assert r.model.joints[r.model.getJointId("jb")].shortname() == "JointModelSpherical"
    assert (r.model.nq, r.model.nv) == (8, 6) and r.actuated == ("j1",)
    assert {f.name for f in pin.buildModelFromXML(_robot(JB)).frames} <= {f.name for f in r.model.frames}
