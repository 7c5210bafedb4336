"""Closure sidecar parsing and validation (the community format, pkm.core.sidecar)."""

import pytest

import pkm
from pkm import ClosureSpecError
from pkm.core.sidecar import parse_sidecar
from pkm.describe.assets import asset_path

GOOD = {"closed_loop": [["tool", "C_BC"]], "type": ["3d"], "name_mot": ["rho1", "rho2", "rho3"]}


def test_parse_good_mapping_and_text():
    s = parse_sidecar(GOOD)
    assert s.pairs == (("tool", "C_BC"),) and s.types == ("3d",) and s.extras == {}
    assert s.joint_names == () and s.joint_types == ()
    s2 = parse_sidecar("closed_loop: [[tool, C_BC]]\ntype: ['6D']\nname_mot: [rho1, rho2, rho3]\n")
    assert s2.types == ("6d",)


@pytest.mark.parametrize(
    "doc, match",
    [
        ({**GOOD, "type": ["3d", "3d"]}, "'type' has 2 entries but 'closed_loop' has 1"),
        ({**GOOD, "type": ["4d"]}, r"type\[0\] = '4d'"),
        ({k: v for k, v in GOOD.items() if k != "name_mot"}, "missing key 'name_mot'"),
        ({**GOOD, "closed_loop": [["tool"]]}, r"closed_loop\[0\] must be a pair"),
        ({**GOOD, "closed_loop": [["tool", "tool"]]}, "on itself"),
        ({**GOOD, "name_mot": ["rho1", "rho1"]}, "twice"),
        ({**GOOD, "name_mot": "rho1"}, "must be a list"),
        ({**GOOD, "name_mot": [1, 2]}, r"name_mot\[0\]"),
        ({**GOOD, "joint_name": ["a"], "joint_type": []}, "'joint_name' has 1 entries but 'joint_type' has 0"),
        ({**GOOD, "joint_name": ["a"], "joint_type": ["BALL"]}, r"joint_type\[0\] = 'BALL'"),
        ({**GOOD, "joint_name": ["a"], "joint_type": ["UJOINT_XX"]}, r"joint_type\[0\] = 'UJOINT_XX'"),
        ({**GOOD, "joint_name": ["a"], "joint_type": ["UJOINT_XW"]}, r"joint_type\[0\]"),
        ({**GOOD, "joint_name": ["a", "a"], "joint_type": ["FIXED", "FIXED"]}, "joint_name lists joint 'a' twice"),
        ({**GOOD, "joint_name": ["rho1"], "joint_type": ["FIXED"]}, "is an actuated joint"),
        ({**GOOD, "joint_name": "a", "joint_type": "FIXED"}, "'joint_name' must be a list"),
        ([1, 2], "must be a mapping"),
    ],
)
def test_malformed(doc, match):
    with pytest.raises(ClosureSpecError, match=match):
        parse_sidecar(doc)


def test_malformed_yaml_names_the_file(tmp_path):
    p = tmp_path / "x.closures.yaml"
    p.write_text("closed_loop: [[tool, C_BC]\n")
    with pytest.raises(ClosureSpecError, match="x.closures.yaml: malformed YAML"):
        parse_sidecar(p)


@pytest.mark.parametrize(
    "change, match",
    [
        ({"closed_loop": [["tool", "nowhere"]]}, "unknown frame 'nowhere'"),
        ({"name_mot": ["rho1", "rho2", "rho9"]}, "unknown joint 'rho9'"),
        ({"closed_loop": [["tool", "link_AC"]]}, "same body"),
    ],
)
def test_unknown_names_against_model(change, match):
    with pytest.raises(ClosureSpecError, match=match):
        pkm.load(asset_path("assisted_pkm"), closures={**GOOD, **change})


def test_six_d_closure_welds_the_links():
    """A '6d' closure between the two link ends also locks the relative rotation at C
    (the revolute C is no longer free): the mechanism loses one degree of freedom."""
    with pytest.raises(ClosureSpecError, match="3 actuated joint.*2 degree"):
        pkm.load(asset_path("assisted_pkm"), closures={**GOOD, "type": ["6d"]})
    assert pkm.load(asset_path("assisted_pkm"), closures=GOOD).mobility == 3


def test_more_actuators_than_mobility_are_refused():
    with pytest.raises(ClosureSpecError, match="rho2 cannot move independently"):
        pkm.load(asset_path("assisted_pkm"), closures={**GOOD, "type": ["6d"]})


def test_types_any_case_and_conversions_upper_cased():
    s = parse_sidecar(
        {**GOOD, "type": ["6D"], "joint_name": ["a", "b", "c"], "joint_type": ["spherical", "Ujoint_xz", "FIXED"]}
    )
    assert s.types == ("6d",)
    assert s.joint_types == ("SPHERICAL", "UJOINT_XZ", "FIXED")
    assert s.conversions == {"a": "SPHERICAL", "b": "UJOINT_XZ", "c": "FIXED"}


def test_unknown_keys_are_kept_raw_for_the_layers_above():
    s = parse_sidecar({**GOOD, "design": {"gamma1_deg": 100}, "note": [1, 2]})
    assert s.extras["design"] == {"gamma1_deg": 100} and s.extras["note"] == [1, 2]
    with pytest.raises(TypeError):
        s.extras["x"] = 1  # read-only
    # the paper layer turns it into a Design when loading, and refuses a bad one
    with pytest.raises(ClosureSpecError, match="design"):
        pkm.load(asset_path("assisted_pkm"), closures={**GOOD, "design": {"gamma1_deg": 100}})


def test_core_sidecar_imports_no_design():
    import pkm.core.sidecar as sc

    assert "Design" not in vars(sc)


def test_yaml_alias_bomb_is_refused_fast():
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]\n"
        for i in range(20)
    )
    with pytest.raises(ClosureSpecError, match="aliases are not supported"):
        parse_sidecar(bomb)


def test_messages_do_not_repeat_unbounded_input():
    long = "x" * 100000
    with pytest.raises(ClosureSpecError) as e:
        parse_sidecar({**GOOD, "closed_loop": [[long, 3]]})
    assert len(str(e.value)) < 300
    with pytest.raises(ClosureSpecError) as e:
        parse_sidecar({**GOOD, "type": [long]})
    assert len(str(e.value)) < 300


def test_oversized_sidecar_is_refused(tmp_path):
    from pkm.core.sidecar import MAX_SIDECAR_BYTES

    p = tmp_path / "big.yaml"
    p.write_text("#" * (MAX_SIDECAR_BYTES + 1))
    with pytest.raises(ClosureSpecError, match="larger than"):
        parse_sidecar(p)


def test_sidecar_discovery(tmp_path):
    from pkm.core.sidecar import sidecar_for

    u = tmp_path / "robot.urdf"
    u.write_text("<robot name='r'><link name='a'/></robot>")
    assert sidecar_for(u) is None
    (tmp_path / "robot.yaml").write_text("x: 1")
    assert sidecar_for(u) == tmp_path / "robot.yaml"
    (tmp_path / "robot.closures.yaml").write_text("x: 1")
    assert sidecar_for(u) == tmp_path / "robot.closures.yaml"  # the explicit name first


def test_frame_lookup_prefers_the_body():
    import pinocchio as pin

    from pkm.core.sidecar import find_frame

    m = pin.Model()
    j = m.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "x")
    m.addFrame(pin.Frame("x", j, 0, pin.SE3.Identity(), pin.FrameType.JOINT))
    body = m.addFrame(pin.Frame("x", j, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    assert find_frame(m, "x") == body and find_frame(m, "nope") is None


def test_closure_spec_refuses_lists_of_different_lengths():
    from pkm.core.sidecar import ClosureSpec

    with pytest.raises(ClosureSpecError, match="2 closure pair.*1 type"):
        ClosureSpec((("a", "b"), ("c", "d")), ("3d",), ("q1",))
    with pytest.raises(ClosureSpecError, match="1 joint_name.*0 joint_type"):
        ClosureSpec((("a", "b"),), ("3d",), ("q1",), joint_names=("j",))
    assert ClosureSpec((("a", "b"),), ("3d",), ("q1",), ("j",), ("FIXED",)).conversions == {"j": "FIXED"}


# -- issue 21: sizes at load ------------------------------------------------------------------------
def test_nesting_is_bounded_before_parsing():
    from pkm.core.sidecar import MAX_DEPTH

    deep = "closed_loop: [[a, b]]\ntype: [3d]\nname_mot: []\nx: " + "[" * 3000 + "]" * 3000 + "\n"
    with pytest.raises(ClosureSpecError, match=f"deeper than {MAX_DEPTH}"):
        parse_sidecar(deep)
    ok = "closed_loop: [[a, b]]\ntype: [3d]\nname_mot: []\nx: " + "[" * 30 + "]" * 30 + "\n"
    assert parse_sidecar(ok).pairs == (("a", "b"),)


def test_the_closure_count_is_bounded():
    from pkm.core.sidecar import MAX_CLOSURES

    n = MAX_CLOSURES + 1
    doc = {"closed_loop": [["a", "b"]] * n, "type": ["3d"] * n, "name_mot": []}
    with pytest.raises(ClosureSpecError, match=f"at most {MAX_CLOSURES}"):
        parse_sidecar(doc)


def _one_joint(tmp_path, sidecar: str):
    (tmp_path / "one.urdf").write_text(
        '<robot name="one"><link name="a"/><link name="b"/><joint name="p" type="prismatic"><parent link="a"/>'
        '<child link="b"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    (tmp_path / "one.closures.yaml").write_text(sidecar)
    return tmp_path / "one.urdf"


def test_the_constraint_jacobian_size_is_bounded(tmp_path):
    """40 '6d' closures on one joint: 240 constraint rows x nv = 1, refused once the limit is one less."""
    from pkm.core import sidecar

    n = 40
    p = _one_joint(tmp_path, f"closed_loop: {[['a', 'b']] * n}\ntype: {['6d'] * n}\nname_mot: []\n".replace("'", ""))
    old = sidecar.MAX_CONSTRAINT_ENTRIES
    sidecar.MAX_CONSTRAINT_ENTRIES = 6 * n - 1
    try:
        with pytest.raises(ClosureSpecError, match="rows x nv"):
            pkm.load(p)
    finally:
        sidecar.MAX_CONSTRAINT_ENTRIES = old


@pytest.mark.parametrize("kind", ["3d", "6d"])
@pytest.mark.parametrize("mot", ["[p]", "[]"])
def test_a_closure_on_a_single_joint_robot_is_clean(tmp_path, kind, mot):
    """nv = 1: a closure that locks the joint (the frames a and b coincide at p = 0 only)."""
    p = _one_joint(tmp_path, f"closed_loop: [[a, b]]\ntype: [{kind}]\nname_mot: {mot}\n")
    try:
        r = pkm.load(p)
    except ClosureSpecError as exc:  # an actuator that the closure locks
        assert "degree" in str(exc) and mot == "[p]"
        return
    assert r.mobility == 0
    q = r.forward([])
    assert abs(float(q[0])) < 1e-9  # the only closed configuration


def test_a_spec_pickles_with_its_default_task_and_home():
    import pickle

    s = parse_sidecar({**GOOD, "effector": "tool", "reference": "table", "home": [0.1, 0.2, 0.3]})
    s2 = pickle.loads(pickle.dumps(s))
    assert (s2.effector, s2.reference, s2.home) == ("tool", "table", (0.1, 0.2, 0.3))
    assert s2 == s


def test_a_home_value_beyond_float_range_is_refused():
    with pytest.raises(ClosureSpecError, match=r"home\[0\] must be a finite number"):
        parse_sidecar({**GOOD, "home": [10**400, 0.0, 0.0]})


@pytest.mark.parametrize(
    "rows, axes", [("xy", ("x", "y")), ("y, x", ("y", "x")), (["x", "rz"], ("x", "rz")), ("full", None)]
)
def test_rows_of_the_default_task_parse_as_task_rows(rows, axes):
    """``rows:`` declares the default task's rows in :func:`pkm.core.task.parse_axes` spelling;
    it survives pickling with the rest of the spec."""
    import pickle

    from pkm.core.task import AXES

    s = parse_sidecar({**GOOD, "rows": rows})
    assert s.rows == (axes or AXES) and "rows" not in s.extras
    assert pickle.loads(pickle.dumps(s)).rows == s.rows
    assert parse_sidecar(GOOD).rows is None


@pytest.mark.parametrize("rows", ["xw", "x,x", "", 5, ["x", 1], {"x": 1}])
def test_bad_rows_are_refused_naming_the_key(rows):
    with pytest.raises(ClosureSpecError, match="<dict>: 'rows': "):
        parse_sidecar({**GOOD, "rows": rows})


def test_a_spec_built_directly_normalises_its_rows():
    from pkm.core.sidecar import ClosureSpec

    assert ClosureSpec((), (), ("a",), rows="y, x").rows == ("y", "x")
    with pytest.raises(ClosureSpecError, match="'rows': unknown task row"):
        ClosureSpec((), (), ("a",), rows="q", source="mine")
