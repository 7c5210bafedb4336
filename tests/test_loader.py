"""pkm.load: bundled assets, designs, sidecar discovery, serial robots, errors."""

import math
import warnings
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


# -- the generic core loader: format, discovery, limits, guards ----------------------------------

import subprocess  # noqa: E402
import sys  # noqa: E402
import textwrap  # noqa: E402

from pkm.core import loader as core  # noqa: E402
from pkm.core import xmlcheck  # noqa: E402
from pkm.errors import PkmWarning  # noqa: E402

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "robots"
#: nq, nv after conversions (shared/robots/README.md)
SHARED_TABLE = {
    "5bar_linkage": (6, 6),
    "robot_delta": (14, 14),
    "cassie_like": (19, 19),
    "digit_like_2legs_6D": (48, 48),
}


def _loop_urdf(
    limit_b='<limit effort="1" velocity="20"/>',
    limit_a='<limit effort="1" velocity="20"/>',
    extra_joint="",
    extra_link="",
):
    """A planar four-bar as an open tree: a (actuated), b, c from the base; d from the base;
    closure frames closedloop1_A (end of c) and closedloop1_B (end of d)."""

    def j(name, parent, child, xyz, lim):
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="0 0 1"/>{lim}</joint>'
        )

    lk = '<inertial><mass value="1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>'
    return "".join(
        [
            '<robot name="fourbar">',
            '<link name="base"/>',
            *(f'<link name="{n}">{lk}</link>' for n in ("la", "lb", "ld")),
            '<link name="closedloop1_A"/>',
            '<link name="closedloop1_B"/>',
            extra_link,
            j("a", "base", "la", "0 0 0", limit_a),
            j("b", "la", "lb", "0.2 0 0", limit_b),
            '<joint name="fa" type="fixed"><parent link="lb"/><child link="closedloop1_A"/>'
            '<origin xyz="0.5 0 0"/></joint>',
            j("d", "base", "ld", "0.5 0 0", limit_b),
            '<joint name="fb" type="fixed"><parent link="ld"/><child link="closedloop1_B"/>'
            '<origin xyz="0.2 0 0"/></joint>',
            extra_joint,
            "</robot>",
        ]
    )


LOOP_YAML = "closed_loop: [[closedloop1_A, closedloop1_B]]\ntype: ['3D']\nname_mot: [a]\n"


def test_urdf_text_and_robot_yaml_discovery(tmp_path):
    u = tmp_path / "robot.urdf"
    u.write_text(_loop_urdf())
    with pytest.warns(PkmWarning, match="closedloop1_A.*no closure sidecar"):
        serial = pkm.load(u)
    assert serial.constraint_models == ()
    (tmp_path / "robot.yaml").write_text(LOOP_YAML)
    with warnings_as_errors():
        r = pkm.load(u)
    assert len(r.constraint_models) == 1 and r.actuated == ("a",) and r.mobility == 1
    assert r.package_dirs == [str(tmp_path.resolve())]  # default: the URDF's folder
    with warnings_as_errors():
        t = core.load(_loop_urdf(), closures=LOOP_YAML)  # URDF text and YAML text
    assert t.source == "<urdf text>" and t.mobility == 1
    with pytest.warns(PkmWarning, match="pass closures="):
        core.load(_loop_urdf())
    # any file name through closures=
    (tmp_path / "loops.anything").write_text(LOOP_YAML)
    assert core.load(u, closures=tmp_path / "loops.anything").mobility == 1


class warnings_as_errors:
    def __enter__(self):
        import warnings

        self._c = warnings.catch_warnings()
        self._c.__enter__()
        warnings.simplefilter("error")

    def __exit__(self, *exc):
        return self._c.__exit__(*exc)


def test_limits_without_lower_upper_mean_no_limit():
    r = core.load(_loop_urdf(limit_a='<limit effort="1" velocity="2" lower="-1" upper="2"/>'), closures=LOOP_YAML)
    m = r.model
    for name in ("b", "d"):  # passive, no lower/upper
        i = m.joints[m.getJointId(name)].idx_q
        assert m.lowerPositionLimit[i] == -math.inf and m.upperPositionLimit[i] == math.inf
    i = m.joints[m.getJointId("a")].idx_q
    assert (m.lowerPositionLimit[i], m.upperPositionLimit[i]) == (-1.0, 2.0)
    # the actuated joint too, when it has none
    r2 = core.load(_loop_urdf(), closures=LOOP_YAML)
    i = r2.model.joints[r2.model.getJointId("a")].idx_q
    assert r2.model.lowerPositionLimit[i] == -math.inf and r2.model.upperPositionLimit[i] == math.inf
    # URDF says [0, 0] for an explicit lower="0" upper="0": kept as written
    r3 = core.load(_loop_urdf(limit_b='<limit effort="1" velocity="2" lower="0" upper="0"/>'), closures=LOOP_YAML)
    i = r3.model.joints[r3.model.getJointId("b")].idx_q
    assert (r3.model.lowerPositionLimit[i], r3.model.upperPositionLimit[i]) == (0.0, 0.0)


def test_package_dirs_forms(tmp_path):
    a, b = tmp_path / "abc", tmp_path / "b"
    a.mkdir(), b.mkdir()
    assert core.package_dirs_list(str(a)) == [str(a)]  # one folder, never split into characters
    assert core.package_dirs_list(a) == [str(a)]
    assert core.package_dirs_list([str(a), b]) == [str(a), str(b)]
    assert core.package_dirs_list(None) == []
    for bad in (5, 2.5, {"a": 1}, [5], ["a", None]):
        with pytest.raises(PkmError, match="package_dirs"):
            pkm.load("fivebar", package_dirs=bad)
    for missing in ("abc", "", [str(a), str(tmp_path / "nope")]):
        with pytest.raises(PkmError, match="package_dirs: no folder at"):
            pkm.load("fivebar", package_dirs=missing)
    assert pkm.load("fivebar", package_dirs=str(a)).package_dirs == [str(a)]


@pytest.mark.parametrize(
    "change, match",
    [
        ("name_mot: [universe]", "'universe'"),
        ("name_mot: [fa]", "'fa', a fixed joint"),
        ("name_mot: [nope]", "unknown joint 'nope'"),
    ],
)
def test_name_mot_must_name_a_movable_joint(change, match):
    with pytest.raises(ClosureSpecError, match=match):
        core.load(_loop_urdf(), closures=LOOP_YAML.replace("name_mot: [a]", change))


def test_mimic_is_refused_clearly():
    mimic = _loop_urdf().replace(
        '<joint name="d" type="revolute">', '<joint name="d" type="revolute"><mimic joint="a"/>'
    )
    with pytest.raises(ClosureSpecError, match="mimic joints are not supported: joint 'd' mimics 'a'"):
        core.load(mimic, closures=LOOP_YAML)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "abc", "1e309", "1_0", "0x10", ""])
def test_non_finite_urdf_numbers_are_refused(bad):
    with pytest.raises(ClosureSpecError, match=r"<mass value> of link 'la'"):
        core.load(_loop_urdf().replace('<mass value="1"/>', f'<mass value="{bad}"/>', 1), closures=LOOP_YAML)
    with pytest.raises(ClosureSpecError, match=r"<origin xyz>"):
        core.load(_loop_urdf().replace('xyz="0.2 0 0"', f'xyz="{bad} 0 0"', 1), closures=LOOP_YAML)


def test_wrong_number_count_is_refused():
    with pytest.raises(ClosureSpecError, match="must have 3 number"):
        core.load(_loop_urdf().replace('xyz="0.2 0 0"', 'xyz="1 2"', 1), closures=LOOP_YAML)


def test_doctype_and_entities_are_refused():
    bomb = (
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]>'
        '<robot name="&b;"><link name="x"/></robot>'
    )
    with pytest.raises(ClosureSpecError, match="DOCTYPE"):
        core.load(bomb)


def test_xml_size_and_nesting_limits(monkeypatch):
    deep = (
        "<robot name='r'>" + "<a>" * (xmlcheck.MAX_XML_DEPTH + 5) + "</a>" * (xmlcheck.MAX_XML_DEPTH + 5) + "</robot>"
    )
    with pytest.raises(ClosureSpecError, match="nested deeper than"):
        core.load(deep)
    monkeypatch.setattr(xmlcheck, "MAX_XML_BYTES", 1000)
    with pytest.raises(ClosureSpecError, match="larger than 1000 bytes"):
        core.load(_loop_urdf())


def test_big_files_are_refused_before_reading(tmp_path, monkeypatch):
    monkeypatch.setattr(xmlcheck, "MAX_XML_BYTES", 1000)
    u = tmp_path / "big.urdf"
    u.write_text(_loop_urdf())
    with pytest.raises(ClosureSpecError, match="big.urdf: URDF larger than 1000 bytes"):
        core.load(u)
    m = _mjcf(tmp_path)
    monkeypatch.setattr(xmlcheck, "MAX_XML_BYTES", m.stat().st_size - 1)
    with pytest.raises(ClosureSpecError, match="MJCF larger than"):
        core.load(m)


def _chain(n, kind):
    parts = ['<robot name="c"><link name="l0"/>']
    for i in range(n):
        parts.append(
            f'<link name="l{i + 1}"/><joint name="j{i}" type="{kind}"><parent link="l{i}"/>'
            f'<child link="l{i + 1}"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        )
    return "".join(parts) + "</robot>"


def _in_child(code: str):
    """Run code in a child process limited to 2 GB of address space: a crash or an
    allocation inside Pinocchio fails the test instead of the test run."""
    pre = "import resource; resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))\n"
    return subprocess.run(
        [sys.executable, "-c", pre + textwrap.dedent(code)], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize(
    "n, kind, match",
    [
        (5000, "fixed", "5000 joints; at most 2000"),  # segfaults Pinocchio's parser unguarded
        (1500, "fixed", "chain of more than 1000 links"),
        (500, "revolute", "500 movable joints; at most 128"),  # gigabytes in createData unguarded
    ],
)
def test_big_trees_are_refused_before_pinocchio(n, kind, match):
    r = _in_child(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_loader import _chain
        import pkm.core.loader as core
        from pkm.errors import ClosureSpecError
        try:
            core.load(_chain({n}, {kind!r}))
        except ClosureSpecError as e:
            print("REFUSED", e)
    """)
    assert r.returncode == 0, r.stderr[-1500:]
    assert "REFUSED" in r.stdout and match in r.stdout, r.stdout


def test_a_chain_within_the_limits_loads():
    r = core.load(_chain(xmlcheck.MAX_TREE_DEPTH, "fixed"))
    assert r.model.nv == 0
    r = core.load(_chain(40, "revolute"))
    assert r.model.nv == 40


def test_actuated_replaces_name_mot_of_a_urdf():
    r = core.load(_loop_urdf(), closures=LOOP_YAML, actuated=["d"])
    assert r.actuated == ("d",) and r.mobility == 1
    with pytest.raises(ClosureSpecError, match=r"name_mot names unknown joint 'aa' \(closest joints: 'a'"):
        core.load(_loop_urdf(), closures=LOOP_YAML, actuated=["aa"])
    with pytest.raises(PkmError, match="actuated must be a list"):
        core.load(_loop_urdf(), closures=LOOP_YAML, actuated="a")


# -- MJCF ---------------------------------------------------------------------------------------

FOURBAR_MJCF = """<mujoco model="fb">
  <worldbody>
    <body name="root">
      <body name="crank">
        <joint name="crank" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.01" mass="1"/>
        <body name="coupler" pos="0.2 0 0">
          <joint name="c1" type="hinge" axis="0 0 1"/>
          <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.01" mass="1"/>
        </body>
      </body>
      <body name="rocker" pos="0.5 0 0">
        <joint name="rocker" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" mass="1"/>
        <body name="rtip" pos="0.1 0 0">
          <joint name="flex" type="hinge" axis="0 0 1" stiffness="50" springref="SPRINGREF"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" mass="1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality><connect body1="coupler" body2="rtip" anchor="0.5 0 0"/></equality>
  ACTUATORS
</mujoco>
"""


TWO_MOTORS = '<actuator><motor joint="crank"/><motor joint="flex"/></actuator>'


def _mjcf(tmp_path, actuators='<actuator><motor joint="crank"/></actuator>', springref="0", name="fb.xml", **subs):
    text = FOURBAR_MJCF.replace("ACTUATORS", actuators).replace("SPRINGREF", springref)
    for a, b in subs.items():
        text = text.replace(a, b)
    p = tmp_path / name
    p.write_text(text)
    return p


def test_mjcf_actuators_springs_and_shared_names(tmp_path):
    r = pkm.load(_mjcf(tmp_path))
    assert r.actuated == ("crank",) and len(r.constraint_models) == 1
    assert not r.model.existJointName("flex") and r.model.nq == 3  # the spring is held
    assert r.mobility == 1
    # a body and its joint share the name 'crank': the frame means the body
    assert r.model.frames[r.frame_id("crank")].type == pin.FrameType.BODY
    from pkm.core.sidecar import find_frame

    assert r.model.frames[find_frame(r.model, "crank")].type == pin.FrameType.BODY
    # named free, the spring stays a joint: undriven with one motor (warned), driven with two
    with pytest.warns(PkmWarning, match="flex are not driven by any actuator"):
        u = core.load(_mjcf(tmp_path), free=["flex"])
    assert u.mobility_info.undriven == ("c1", "rocker", "flex")
    f = core.load(_mjcf(tmp_path, actuators=TWO_MOTORS, name="fb2.xml"))
    assert f.model.existJointName("flex") and f.model.nq == 4 and f.mobility == 2
    with pytest.raises(PkmError, match="free names unknown joint 'nope'"):
        core.load(_mjcf(tmp_path), free=["nope"])
    with pytest.raises(PkmError, match="free names 'crank', an actuated joint"):
        core.load(_mjcf(tmp_path), free=["crank"])


@pytest.mark.parametrize("compiler, springref", [("", "17.188733853924695"), ('<compiler angle="radian"/>', "0.3")])
def test_mjcf_spring_held_at_its_reference_keeps_the_closure(tmp_path, compiler, springref):
    """The closure on the body of a locked spring joint is moved onto its parent: its residual
    equals the original model's with the spring at springref (0.3 rad, written in degrees by
    default or in radians), at random configurations."""
    path = _mjcf(tmp_path, springref=springref, **{"<worldbody>": compiler + "<worldbody>"})
    held = core.load(path)
    full = core.load(
        _mjcf(
            tmp_path,
            actuators=TWO_MOTORS,
            springref=springref,
            name="full.xml",
            **{"<worldbody>": compiler + "<worldbody>"},
        )
    )  # flex driven: not held
    rng = np.random.default_rng(3)
    for _ in range(5):
        crank, c1, rocker = rng.uniform(-1, 1, 3)
        qh = np.zeros(held.model.nq)
        qf = np.zeros(full.model.nq)
        for m, q, vals in ((held.model, qh, {}), (full.model, qf, {"flex": 0.3})):
            for n, v in {"crank": crank, "c1": c1, "rocker": rocker, **vals}.items():
                q[m.joints[m.getJointId(n)].idx_q] = v
        np.testing.assert_allclose(held.constraint_residual(qh), full.constraint_residual(qf), atol=1e-12)
        assert np.linalg.norm(held.constraint_residual(qh)) > 1e-3  # a real, non-trivial comparison


def test_mjcf_without_actuators_takes_them_from_an_argument_or_a_sidecar(tmp_path):
    p = _mjcf(tmp_path, actuators="")
    with pytest.raises(ClosureSpecError, match="needs actuated joints"):
        core.load(p)
    assert core.load(p, actuated=["c1"]).actuated == ("c1",)
    side = {"closed_loop": [], "type": [], "name_mot": ["rocker"]}
    assert core.load(p, closures=side).actuated == ("rocker",)
    assert core.load(_mjcf(tmp_path, name="b.xml"), actuated=["c1"]).actuated == ("c1",)  # replaces <actuator>
    with pytest.raises(PkmError, match="names its actuators"):
        core.load(_mjcf(tmp_path, name="b2.xml"), closures=side)
    with pytest.raises(ClosureSpecError, match="unknown joint 'zz'"):
        core.load(p, actuated=["zz"])


@pytest.mark.parametrize("bad", ["nan 0 0", "inf 0 0", "abc 0 0", "1 2", "1e309 0 0", "0 0 0 0"])
def test_mjcf_numbers_are_checked_before_pinocchio(tmp_path, bad):
    p = _mjcf(tmp_path, **{'<body name="coupler" pos="0.2 0 0">': f'<body name="coupler" pos="{bad}">'})
    with pytest.raises(ClosureSpecError, match=r"<body 'coupler'> attribute 'pos'"):
        core.load(p)


def test_mjcf_mass_must_be_finite(tmp_path):
    p = _mjcf(tmp_path, **{'size="0.01" mass="1"/>': 'size="0.01" mass="nan"/>'})
    with pytest.raises(ClosureSpecError, match="attribute 'mass'"):
        core.load(p)


def test_mjcf_joint_coupling_is_refused(tmp_path):
    p = _mjcf(tmp_path, **{"</equality>": '<joint joint1="rocker" joint2="crank"/></equality>'})
    with pytest.raises(ClosureSpecError, match="mimic joints are not supported: joint 'rocker' mimics 'crank'"):
        core.load(p)


# -- the community's robots ---------------------------------------------------------------------


@pytest.mark.skipif(not SHARED.is_dir(), reason=f"{SHARED} is absent (CI keeps a copy of shared/ beside the clone)")
@pytest.mark.parametrize("name", sorted(SHARED_TABLE))
def test_shared_robots_load_with_their_sidecar(name):
    d = SHARED / name
    with warnings_as_errors(), warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message=".*idle motion", category=PkmWarning
        )  # counted in test_community_robots
        r = pkm.load(d / "robot.urdf", package_dirs=d)
    assert (r.model.nq, r.model.nv) == SHARED_TABLE[name]
    assert len(r.constraint_models) == len(r.spec.pairs) > 0
    for j in range(1, r.model.njoints):  # every revolute of these files has no lower/upper but one
        i = r.model.joints[j].idx_q
        lo, hi = r.model.lowerPositionLimit[i], r.model.upperPositionLimit[i]
        assert (
            (lo, hi) == (-math.inf, math.inf)
            or (name, r.model.names[j], hi) == ("robot_delta", "mot1_rod1", pytest.approx(math.pi / 2))
            or hi == pytest.approx(math.pi / 2)
        )


def test_mjcf_floating_base_ball_joint_and_degrees(tmp_path):
    """The shape of Pinocchio's closed_chain.xml (a Cassie): a free-flyer root, a ball joint,
    hinge ranges in degrees, no <actuator> (actuated joints given), springs held."""
    p = _mjcf(
        tmp_path,
        actuators="",
        **{
            '<body name="root">': '<body name="root" pos="0 0 1"><freejoint/>',
            '<joint name="rocker" type="hinge" axis="0 0 1"/>': '<joint name="rocker" type="ball"/>',
            '<joint name="c1" type="hinge" axis="0 0 1"/>': (
                '<joint name="c1" type="hinge" axis="0 0 1" range="-15 22.5"/>'
            ),
        },
    )
    with pytest.warns(PkmWarning, match="idle motion.*rocker"):  # the ball joint spins about the rod
        r = core.load(p, actuated=["crank"])
    m = r.model
    assert m.joints[1].shortname() == "JointModelFreeFlyer" and (m.nq, m.nv) == (7 + 1 + 1 + 4, 6 + 1 + 1 + 3)
    assert m.joints[m.getJointId("rocker")].shortname() == "JointModelSpherical"
    assert not m.existJointName("flex") and len(r.constraint_models) == 1
    i = m.joints[m.getJointId("c1")].idx_q
    np.testing.assert_allclose([m.lowerPositionLimit[i], m.upperPositionLimit[i]], np.radians([-15, 22.5]))


def test_mjcf_spring_stiffness_from_default_classes(tmp_path):
    p = _mjcf(
        tmp_path,
        **{
            "<worldbody>": '<default><default class="spring"><joint stiffness="10" springref="0.2"/></default>'
            '<default class="stiff"><joint stiffness="5"/></default></default><worldbody>',
            'stiffness="50" springref="0"': 'class="spring"',
        },
    )
    r = core.load(p)
    assert not r.model.existJointName("flex") and r.model.nq == 3
    # a childclass on a body reaches its joints
    p2 = _mjcf(
        tmp_path,
        name="c.xml",
        **{
            "<worldbody>": '<default><default class="stiff"><joint stiffness="5"/></default></default><worldbody>',
            'stiffness="50" springref="0"': "",
            '<body name="rtip" pos="0.1 0 0">': '<body name="rtip" pos="0.1 0 0" childclass="stiff">',
        },
    )
    assert not core.load(p2).model.existJointName("flex")
    # no stiffness anywhere: a free joint
    p3 = _mjcf(tmp_path, name="d.xml", **{'stiffness="50" springref="0"': ""})
    with pytest.warns(PkmWarning, match="flex are not driven"):  # a joint, undriven: warned
        core.load(p3)


def test_public_load_passes_mjcf_options_and_urdf_text(tmp_path):
    p = _mjcf(tmp_path, actuators="")
    assert not pkm.load(p, actuated=["crank"]).model.existJointName("flex")
    with pytest.warns(PkmWarning, match="flex are not driven"):  # free= reached the MJCF loader
        pkm.load(p, actuated=["crank"], free=["flex"])
    # a bundled name takes actuated= and free= as its URDF path does (not "MJCF only")
    with pytest.warns(PkmWarning, match=r"p1, q2, p2 are not driven"):
        assert pkm.load("fivebar", actuated=["q1"]).actuated == ("q1",)
    with pytest.raises(PkmError, match="free names 'a', an actuated joint"):
        pkm.load(_loop_urdf(), closures=LOOP_YAML, free=["a"])
    r = pkm.load(_loop_urdf(), closures=LOOP_YAML)
    assert r.source == "<urdf text>" and r.mobility == 1


#: rank of the constraint Jacobian at closure, mobility (shared/robots/README.md)
SHARED_CLOSED = {"5bar_linkage": (3, 3), "robot_delta": (9, 5), "cassie_like": (12, 7), "digit_like_2legs_6D": (36, 12)}


@pytest.mark.skipif(not SHARED.is_dir(), reason=f"{SHARED} is absent (CI keeps a copy of shared/ beside the clone)")
@pytest.mark.parametrize("name", sorted(SHARED_TABLE))
def test_shared_robots_close_at_motors_zero_with_the_readme_rank(name):
    """The loaded model (conversions applied, limits open) closes at motors = 0 with the
    README's constraint rank: the test's own solver, not robot.forward."""
    from .closing import closed_configuration

    d = SHARED / name
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*idle motion", category=PkmWarning)
        r = pkm.load(d / "robot.urdf", package_dirs=d)
    q = closed_configuration(r, np.zeros(len(r.actuated)))
    assert np.linalg.norm(r.constraint_residual(q)) <= 1e-10
    sv = np.linalg.svd(r.constraint_jacobian(q), compute_uv=False)
    rank = int(np.sum(sv > 1e-8 * sv[0]))
    assert (rank, r.model.nv - rank) == SHARED_CLOSED[name]


_J = (
    '<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
)


@pytest.mark.parametrize(
    "text, match",
    [
        ('<robot name="r"></robot>', "at least one <link>"),
        ('<robot name="r"><link name="a"/><link name="b"/></robot>', "one root link; this one has 2: 'a', 'b'"),
        ('<robot name="r"><link name="a"/><link name="a"/></robot>', "two <link> elements named 'a'"),
        (
            '<robot name="r"><link name="a"/><link name="b"/><link name="c"/>'
            + _J.format(n="j", p="a", c="b")
            + _J.format(n="j", p="b", c="c")
            + "</robot>",
            "two <joint> elements named 'j'",
        ),
        (
            '<robot name="r"><link name="a"/>' + _J.format(n="j", p="a", c="zz") + "</robot>",
            "joint 'j': child link 'zz' is not a <link>",
        ),
        (
            '<robot name="r"><link name="a"/><link name="b"/>'
            + _J.format(n="j", p="a", c="b")
            + _J.format(n="k", p="b", c="a")
            + "</robot>",
            "loop of links",
        ),
        (
            '<robot name="r"><link name="a"/><link name="b"/><link name="c"/>'
            + _J.format(n="j", p="a", c="b")
            + _J.format(n="k", p="c", c="b")
            + "</robot>",
            "link 'b' has two parent joints",
        ),
        ("<mujoco/>", "root element must be <robot>, got 'mujoco'"),
    ],
)
def test_urdf_structure_is_checked_before_pinocchio(text, match):
    """Refused with a message naming what is wrong (urdfdom would print to stderr or misparse)."""
    with pytest.raises(ClosureSpecError, match=match):
        core.load(text)


def test_a_robot_without_joints_loads():
    r = core.load('<robot name="r"><link name="a"/></robot>')
    assert r.model.nq == 0 and r.actuated == ()


@pytest.mark.parametrize(
    "old, new, match",
    [
        ('body2="rtip"', 'body2="nope"', "attribute 'body2' names no body of this file: 'nope'"),
        ('<connect body1="coupler" body2="rtip"', '<connect site1="s1" site2="s2"', "'site1' names no site"),
        ('springref="0"/>', 'springref="0"><site name="x"/></joint>', "<joint 'flex'> holds <site>"),
    ],
)
def test_mjcf_closure_naming_nothing_is_refused_before_pinocchio(tmp_path, old, new, match):
    """Pinocchio's MJCF parser reads past its tables for a <connect> naming a missing body or
    site (a crash seen in the hostile corpus); the loader refuses it first."""
    with pytest.raises(ClosureSpecError, match=match):
        core.load(_mjcf(tmp_path, **{old: new}))


# -- messages naming the cause (issue 18) ------------------------------------------------------------


@pytest.mark.parametrize("wrong", ["robot.closure.yaml", "robot.closures.yml", "robot_closures.yaml"])
def test_a_misnamed_sidecar_beside_the_urdf_is_named(tmp_path, wrong):
    u = tmp_path / "robot.urdf"
    u.write_text(_loop_urdf())
    (tmp_path / wrong).write_text(LOOP_YAML)
    with pytest.raises(
        ClosureSpecError,
        match=rf"found {wrong}; sidecars are named robot.closures.yaml or robot.yaml .*, or pass closures=",
    ):
        pkm.load(u)
    assert len(pkm.load(u, closures=tmp_path / wrong).constraint_models) == 1
    (tmp_path / wrong).unlink()
    # the sidecars of the folder's other URDFs are theirs, and a YAML file without closed_loop is no sidecar
    for other in ("robot_v2", "other"):
        (tmp_path / f"{other}.urdf").write_text(_loop_urdf())
        (tmp_path / f"{other}.closures.yaml").write_text(LOOP_YAML)
    (tmp_path / "notes.yaml").write_text("colour: red\n")
    with pytest.warns(PkmWarning, match="no closure sidecar"):
        pkm.load(u)


def test_a_joint_name_typo_names_the_joint_and_the_closest_ones(tmp_path):
    side = LOOP_YAML + "joint_name: [bb]\njoint_type: [SPHERICAL]\n"
    with pytest.raises(ClosureSpecError, match=r"joint_name\[0\] names unknown joint 'bb' \(closest joints: 'b'"):
        core.load(_loop_urdf(), closures=side)


@pytest.mark.parametrize("kw", [{"actuated": 5}, {"free": None}, {"free": 5}, {"actuated": [1]}, {"free": b"j"}])
def test_actuated_and_free_of_the_wrong_kind_are_refused(tmp_path, kw):
    from tests.mjcf_fixtures import write

    pytest.importorskip("mujoco")
    with pytest.raises(PkmError, match="must be a list of joint names"):
        pkm.load(write(tmp_path, "defaults"), **kw)
    for src in (asset_path("fivebar"), "fivebar"):  # a bundled name as its URDF
        with pytest.raises(PkmError, match="must be a list of joint names"):
            pkm.load(src, **kw)


# -- actuated= and free=: names listed twice, joints free= cannot apply to, bundled names -------------
@pytest.mark.parametrize("kind", ["urdf", "mjcf", "bundled"])
@pytest.mark.parametrize(
    "key, names", [("actuated", ["q1", "q1"]), ("free", ["p2", "p2"]), ("actuated", ["q2", "q1", "q2"])]
)
def test_a_joint_listed_twice_is_named(tmp_path, kind, key, names):
    """``actuated=['q1', 'q1']`` is a typo, not a mobility problem: 'listed twice', naming the joint,
    on every path (the MJCF one used to answer with the dependent-actuator message)."""
    from pkm.describe.export import export_robot_mjcf

    src = {"urdf": asset_path("fivebar"), "bundled": "fivebar"}.get(kind)
    if kind == "mjcf":
        src = export_robot_mjcf(pkm.load("fivebar"), tmp_path / "m")
    with pytest.raises(PkmError, match=rf"{key} lists joint '{names[-1]}' twice"):
        pkm.load(src, **{key: names})


def test_free_refuses_a_joint_the_actuators_and_loops_determine(tmp_path):
    """The five-bar is fully driven: its passive joints p1, p2 follow from q1, q2 through the loop,
    so ``free=['p1']`` means nothing and is refused (it used to be accepted and ignored), on the
    URDF path, the bundled name and the command line. An under-actuated five-bar's undriven joints
    are acknowledged (no warning); an idle joint is named as such."""
    from pkm.cli.main import main
    from tests import closed_fixtures as cf

    for src in (asset_path("fivebar"), "fivebar"):
        with pytest.raises(PkmError, match="free names 'p1', a joint the actuators and loop closures determine"):
            pkm.load(src, free=["p1"])
    argv = ["analyze", "fivebar", "--free", "p1", "--grid", "4", "--quiet", "--out", str(tmp_path / "o")]
    assert main(argv) == 2 and not (tmp_path / "o").exists()
    side = {"closed_loop": [["tool", "tip_2"]], "type": ["3d"], "name_mot": ["q1"]}
    with warnings_as_errors():  # q1 alone: p1, q2, p2 undriven, acknowledged
        u = pkm.load(asset_path("fivebar"), closures=side, free=["p1", "q2", "p2"])
    assert u.mobility_info.undriven == ("p1", "q2", "p2")
    urdf, coax = cf.coaxial_fivebar()  # e1/e2: the welded tip body's idle spin
    p = cf.write(tmp_path / "coax", "coax", urdf, coax)
    with pytest.raises(PkmError, match="free names 'e1', a joint of an idle motion"):
        pkm.load(p, free=["e1"])


def test_a_bundled_name_takes_actuated_and_free_as_its_urdf_does():
    """``pkm.load('fivebar', ...)`` said "MJCF only"; now it is its URDF with the same options:
    the same robot, the same undriven motions, the same refusals."""
    with pytest.warns(PkmWarning, match="p1, q2, p2 are not driven") as by_name:
        a = pkm.load("fivebar", actuated=["q1"])
    with pytest.warns(PkmWarning, match="p1, q2, p2 are not driven") as by_path:
        b = pkm.load(asset_path("fivebar"), actuated=["q1"])
    assert len(by_name) == len(by_path) == 1
    assert a.actuated == b.actuated == ("q1",) and a.mobility_info == b.mobility_info
    with warnings_as_errors():
        c = pkm.load("fivebar", actuated=["q1"], free=["p1", "q2", "p2"])
        assert c.mobility_info.undriven == ("p1", "q2", "p2")
        swapped = pkm.load("fivebar", actuated=["q2", "q1"])
        assert swapped.actuated == ("q2", "q1")
        np.testing.assert_allclose(swapped.forward([0.3, 0.2]), pkm.load("fivebar").forward([0.2, 0.3]), atol=1e-9)
        paper = pkm.load("assisted_pkm", actuated=["rho2", "rho1", "rho3"], gamma1_deg=50)
        assert paper.actuated == ("rho2", "rho1", "rho3") and paper.design.gamma1_deg == pytest.approx(50)
    with pytest.raises(PkmError, match="free names 'rho3'"):
        pkm.load("assisted_pkm", free=["rho3"])
