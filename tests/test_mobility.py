"""Mobility at closure, idle motions (warned, named), dependent and missing actuators."""

import math
import warnings

import numpy as np
import pytest

import pkm
from pkm.core.mobility import analyze, loop_joints
from pkm.errors import ClosureSpecError, PkmError, PkmWarning, UnreachableError

from . import closed_fixtures as F


def _write(tmp_path, name, urdf=None, side=None):
    if urdf is None:
        urdf, side = getattr(F, name)()
    return F.write(tmp_path, name, urdf, side)


def test_coaxial_fivebar_six_d_on_a_planar_loop_has_one_idle_motion(tmp_path):
    p = _write(tmp_path, "coaxial_fivebar")
    with pytest.warns(PkmWarning, match=r"1 idle motion\(s\) of joint\(s\) e1, e2"):
        r = pkm.load(p)
    info = r.mobility_info
    assert r.residual_size == 6 and info.rank == 3  # the rank, not the 6 rows
    assert (r.mobility, len(r.actuated), info.idle) == (3, 2, 1)
    assert info.closed and info.dependent == () and info.uncontrolled == 0


def test_rod_spinning_between_a_ball_and_a_point_is_idle(tmp_path):
    p = _write(tmp_path, "rssr")
    with pytest.warns(PkmWarning, match=r"joint\(s\) s_x, s_y, s_z"):
        r = pkm.load(p)
    assert (r.mobility, len(r.actuated), r.mobility_info.idle, r.mobility_info.rank) == (2, 1, 1, 3)


def test_machines_without_idle_motions_load_silently(assisted, orthoglide):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fb = pkm.load("fivebar")
    for r, mob in ((assisted, 3), (orthoglide, 2), (fb, 2)):
        assert r.mobility == mob and r.mobility_info.idle == 0 and r.mobility_info.closed


def test_dependent_actuator_is_named():
    from pkm.describe.assets import asset_path

    with pytest.raises(ClosureSpecError, match=r"3 actuated joint\(s\).*2 degree\(s\).*p1 cannot move independently"):
        pkm.load(
            asset_path("fivebar"),
            closures={"closed_loop": [["tool", "tip_2"]], "type": ["3d"], "name_mot": ["q1", "q2", "p1"]},
        )


def test_missing_actuator_names_the_undriven_joints_in_one_warning():
    from pkm.describe.assets import asset_path

    side = {"closed_loop": [["tool", "tip_2"]], "type": ["3d"], "name_mot": ["q1"]}
    with pytest.warns(PkmWarning, match=r"1 actuated joint\(s\).*2 degree\(s\).*p1, q2, p2 are not driven") as seen:
        r = pkm.load(asset_path("fivebar"), closures=side)
    assert len(seen) == 1 and r.mobility_info.undriven == ("p1", "q2", "p2")
    # free= acknowledges them: no warning; actuated= drives them: fully actuated
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert pkm.load(asset_path("fivebar"), closures=side, free=["p1", "q2", "p2"]).mobility_info.undriven
        assert pkm.load(asset_path("fivebar"), closures=side, actuated=["q1", "q2"]).mobility_info.undriven == ()
    with pytest.raises(PkmError, match="free names unknown joint 'q3' \\(closest joints: 'q2', 'q1'\\)"):
        pkm.load(asset_path("fivebar"), closures=side, free=["q3"])


def test_actuating_an_idle_joint_makes_it_controlled(tmp_path):
    urdf, side = F.coaxial_fivebar()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no idle warning any more
        r = pkm.load(_write(tmp_path, "coax3", urdf, {**side, "name_mot": ["q1", "q2", "e1"]}))
    assert (r.mobility, r.mobility_info.idle) == (3, 0)


def test_a_robot_that_cannot_close_loads_and_forward_refuses(tmp_path):
    for name in ("gap_fivebar", "far_fivebar"):
        with pytest.warns(PkmWarning, match=r"do not close.*least closure residual found \d.*tool=tip_2 stay open"):
            r = pkm.load(_write(tmp_path, name))
        assert r.mobility_info.residual > 0.1 and r.mobility_info.open_closures == ("tool=tip_2",)
        assert not r.mobility_info.closed and r.mobility == 2  # generic rank of sampled configurations
        with pytest.raises(UnreachableError):
            r.forward([0.0, 0.0])


def test_mobility_measured_with_the_actuators_released_when_home_does_not_close(tmp_path):
    urdf, side = F._fivebar_3d("wide", 1.9, 0.6, 0.4, 0.0)  # closes only with the arms folded inward
    r = pkm.load(_write(tmp_path, "wide", urdf, side))
    assert r.mobility_info.closed and r.mobility == 2  # measured at a closure found with the actuators free
    with pytest.raises(UnreachableError):
        r.forward([0.0, 0.0])
    q = r.forward([0.0, math.pi - 0.2])
    assert np.linalg.norm(r.constraint_residual(q)) <= 1e-10
    assert r.mobility_info.closed and r.mobility == 2 and r.mobility_info.rank == 2


def test_floating_base_columns_do_not_count(tmp_path):
    with pytest.warns(PkmWarning, match="rod_ball"):
        leg = pkm.load(_write(tmp_path, "leg", F.floating_leg_mjcf()))
    assert leg.floating and leg.model.nv == 12 and list(leg.base_idx_v) == list(range(6))
    assert (leg.mobility, len(leg.actuated), leg.mobility_info.idle) == (3, 2, 1)
    four = pkm.load(_write(tmp_path, "four", F.floating_fourbar_mjcf()))
    assert four.floating and (four.mobility, four.mobility_info.idle) == (1, 0)


def test_loop_joints_and_analyze_at_a_closed_configuration(tmp_path):
    with pytest.warns(PkmWarning):
        r = pkm.load(_write(tmp_path, "rssr"))
    names = {r.model.names[j] for j in loop_joints(r)}
    assert names == {"crank_joint", "s_x", "s_y", "s_z", "rocker_joint"}
    info = analyze(r, r.forward([0.3]))
    assert (info.mobility, info.idle, info.idle_joints) == (2, 1, ("s_x", "s_y", "s_z"))


# -- under-actuated and unclosable robots (issue 18) --------------------------------------------------


def underactuated_leg() -> tuple[str, dict]:
    """A leg: an unactuated hip joint about x (``free_hip_x``), then a planar loop about y
    of mobility 2 (thigh ``hip_y``, shin ``knee``, crank ``crank``, rod ``rod_pin``; the
    rod's end pinned to the shin by a '3d' closure, closed at q = 0) with one motor,
    ``hip_y``: two undriven motions."""
    L, J = F._link, F._joint
    parts = [L(n) for n in ("base", "hip", "thigh", "shin", "foot", "knee_pin", "crank", "rod", "rod_end")]
    parts += [
        J("free_hip_x", "revolute", "base", "hip", axis=(1, 0, 0), limits=(-1.0, 1.0)),
        J("hip_y", "revolute", "hip", "thigh", axis=(0, 1, 0), limits=(-1.0, 1.0)),
        J("knee", "revolute", "thigh", "shin", (0, 0, -0.4), axis=(0, 1, 0)),
        J("foot_joint", "fixed", "shin", "foot", (0, 0, -0.4)),
        J("knee_pin_joint", "fixed", "shin", "knee_pin", (0.05, 0, -0.1)),
        J("crank", "revolute", "hip", "crank", (0.1, 0, 0), axis=(0, 1, 0)),
        J("rod_pin", "revolute", "crank", "rod", (0.08, 0, 0), axis=(0, 1, 0)),
        J("rod_end_joint", "fixed", "rod", "rod_end", (-0.13, 0, -0.5)),
    ]
    side = {"closed_loop": [["rod_end", "knee_pin"]], "type": ["3d"], "name_mot": ["hip_y"]}
    return F._robot("underactuated_leg", parts), side


def test_underactuated_leg_loads_with_one_warning_and_solves_by_least_change(tmp_path):
    p = _write(tmp_path, "leg", *underactuated_leg())
    with pytest.warns(PkmWarning, match=r"2 motion\(s\) of joint\(s\) free_hip_x, crank, rod_pin, knee are not driven"):
        r = pkm.load(p)
    info = r.mobility_info
    assert (r.mobility, len(r.actuated), info.uncontrolled, info.idle) == (3, 1, 2, 0)
    assert info.undriven == ("free_hip_x", "crank", "rod_pin", "knee")
    m = r.model
    ix = m.joints[m.getJointId("free_hip_x")].idx_q
    seed = r.forward([0.0])
    seed[ix] = 0.3  # the undriven hip: forward keeps it where the seed has it
    q0 = r.forward([0.2], seed=seed)
    assert np.linalg.norm(r.constraint_residual(q0)) <= 1e-10 and abs(q0[ix] - 0.3) <= 1e-12
    # least change: a small move of the motor changes the passive joints by the minimum-norm
    # solution of the linearized closure (-J_p^+ J_a da), to second order
    Jc = r.constraint_jacobian(q0)
    pas, act = r.passive_idx_v, r.actuated_idx_v
    da = 1e-4
    q1 = r.forward([0.2 + da], seed=q0)
    predicted = -np.linalg.pinv(Jc[:, pas], rcond=1e-10) @ Jc[:, act] @ [da]
    np.testing.assert_allclose(q1[pas] - q0[pas], predicted, atol=1e-7)
    assert np.abs(predicted).max() > 1e-5
    # the minimum-norm Jacobian equals central differences of forward seeded at q0
    for frame in ("foot", "rod_end"):
        J = r.jacobian(q0, frame=frame, reference="world", rows="xyz")
        h = 1e-5
        fd = (
            r.frame_position(r.forward([0.2 + h], seed=q0), frame)
            - r.frame_position(r.forward([0.2 - h], seed=q0), frame)
        ) / (2 * h)
        np.testing.assert_allclose(J[:, 0], fd, atol=1e-6)
        assert np.abs(fd).max() > 0.05


def test_actuated_and_free_drive_or_acknowledge_undriven_motions(tmp_path):
    p = _write(tmp_path, "leg", *underactuated_leg())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = pkm.load(p, actuated=["free_hip_x", "hip_y", "crank"])
        assert r.mobility_info.undriven == () and r.mobility == 3
        assert pkm.load(p, free=["free_hip_x", "knee", "crank", "rod_pin"]).mobility_info.uncontrolled == 2
    with pytest.warns(PkmWarning, match="not driven"):  # free names only some of them: still warned
        pkm.load(p, free=["free_hip_x"])


def _weld_fivebar(roll: float = 0.0) -> tuple[str, dict]:
    urdf, side = F._fivebar_3d("weld", 0.5, 0.6, 0.8, 0.0)
    if roll:
        urdf = urdf.replace(
            '<child link="tip_2"/><origin xyz="0.8 0.0 0.0" rpy="0.0 0.0 0.0"/>',
            f'<child link="tip_2"/><origin xyz="0.8 0.0 0.0" rpy="{roll} 0 0"/>',
        )
        assert f'rpy="{roll} 0 0"' in urdf
    return urdf, {**side, "type": ["6d"]}


def test_a_6d_closure_that_over_constrains_is_named(tmp_path):
    """A weld where the loop closes on a pin: the two arms' tips welded (3 planar equations
    for 4 joints): q2 depends on q1, because of the closure's type ('3d' would do)."""
    with pytest.raises(
        ClosureSpecError,
        match=r"q2 cannot move independently of the others; closure\(s\) tool=tip_2 of type '6d' over-constrain",
    ):
        pkm.load(_write(tmp_path, "weld", *_weld_fivebar()))
    urdf, side = _weld_fivebar()
    assert pkm.load(_write(tmp_path, "pin", urdf, {**side, "type": ["3d"]})).mobility == 2


def test_an_unclosable_6d_loop_loads_with_a_warning_and_forward_raises(tmp_path):
    """The weld's second frame rolled 0.5 rad out of the plane: no configuration closes it."""
    with pytest.warns(PkmWarning, match=r"do not close .*least closure residual found 0\.\d+.*tool=tip_2 stay open"):
        r = pkm.load(_write(tmp_path, "rolled", *_weld_fivebar(0.5)))
    assert not r.mobility_info.closed and r.mobility_info.residual >= 0.5 - 1e-6
    with pytest.raises(UnreachableError, match="cannot close"):
        r.forward([0.1, -0.1])
