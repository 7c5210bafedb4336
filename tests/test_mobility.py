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
