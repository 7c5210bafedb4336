"""Closed-loop forward kinematics: closure, agreement with the analytic solution, modes, errors."""

import math
import re

import numpy as np
import pytest

import pkm
from pkm import JointLimitError, PkmError, UnreachableError
from pkm.paper.analytic import forward_c

from .conftest import sample_working_configurations

rng = np.random.default_rng(2)


def test_closes_and_matches_analytic(assisted):
    d = assisted.design
    for rho in sample_working_configurations(d, 100, rng):
        q = assisted.forward(rho)
        assert np.linalg.norm(assisted.constraint_residual(q)) <= 1e-10
        C = assisted.frame_position(q, "tool", "world")
        np.testing.assert_allclose(C[:2], forward_c(d, rho[0], rho[1]), atol=1e-10)
        np.testing.assert_allclose(q[assisted.actuated_idx_q], rho, atol=0)


def test_newton_from_a_perturbed_seed_converges_to_the_same_mode(assisted):
    for rho in sample_working_configurations(assisted.design, 30, rng):
        q0 = assisted.forward(rho)
        seed = q0 + np.where(np.isin(np.arange(5), assisted.passive_idx_v), rng.normal(0, 0.15, 5), 0.0)
        q = assisted.forward(rho, seed=seed)
        np.testing.assert_allclose(q, q0, atol=1e-9)
        assert np.linalg.norm(assisted.constraint_residual(q)) <= 1e-10


def test_other_assembly_mode_through_the_seed(assisted):
    rho = [0.9, 0.8, 0.0]
    d = assisted.design
    Cm = forward_c(d, rho[0], rho[1], mode=-1)
    # seed: passive angles of the other intersection
    from pkm.paper.frames import slider_axes_world
    from pkm.paper.seed import _signed_angle

    r1, r2, _ = slider_axes_world(d)
    seed = assisted.forward(rho).copy()
    seed[1] = _signed_angle(-r1, Cm - rho[0] * r1)
    seed[3] = _signed_angle(-r2, Cm - rho[1] * r2)
    q = assisted.forward(rho, seed=seed + 0.05)
    np.testing.assert_allclose(assisted.frame_position(q)[:2], Cm, atol=1e-10)


def test_generic_newton_without_analytic_seed():
    """A robot loaded without the design extension: neutral seed, pure Newton."""
    from pkm.describe.assets import asset_path

    spec = {"closed_loop": [["tool", "C_BC"]], "type": ["3d"], "name_mot": ["rho1", "rho2", "rho3"]}
    r = pkm.load(asset_path("assisted_pkm"), closures=spec)
    assert getattr(r, "design", None) is None  # a plain ClosedLoopRobot: no paper design
    for rho in ([1.0, 1.0, 0.0], [0.7, 0.8, 0.5], [1.2, 0.6, -0.3]):
        q = r.forward(rho)
        assert np.linalg.norm(r.constraint_residual(q)) <= 1e-10
        np.testing.assert_allclose(r.frame_position(q)[:2], forward_c(pkm.Design(), rho[0], rho[1]), atol=1e-10)


def test_unreachable(assisted):
    with pytest.raises(UnreachableError):
        assisted.forward([1.5, 1.5, 0.0])
    spec = {"closed_loop": [["tool", "C_BC"]], "type": ["3d"], "name_mot": ["rho1", "rho2", "rho3"]}
    from pkm.describe.assets import asset_path

    r = pkm.load(asset_path("assisted_pkm"), closures=spec)
    with pytest.raises(UnreachableError, match="cannot close"):
        r.forward([1.5, 1.5, 0.0])


def test_joint_limits_named(assisted):
    with pytest.raises(JointLimitError, match=r"joint 'rho3': value 1.2 is outside its limits \[-1, 1\]") as e:
        assisted.forward([0.5, 0.5, 1.2])
    assert (e.value.joint, e.value.lower, e.value.upper) == ("rho3", -1.0, 1.0)
    with pytest.raises(JointLimitError, match="rho1"):
        assisted.forward([-0.1, 0.5, 0.0])


@pytest.mark.parametrize("bad", [[0.5, 0.5], [0.5, 0.5, 0.0, 0.1], [math.nan, 0.5, 0], [0.5, math.inf, 0], "abc", None])
def test_bad_actuated_values(assisted, bad):
    with pytest.raises(PkmError):
        assisted.forward(bad)


def test_bad_seed(assisted):
    with pytest.raises(PkmError, match="nq = 5"):
        assisted.forward([0.5, 0.5, 0.0], seed=[0.0] * 4)
    with pytest.raises(PkmError, match="non-finite"):
        assisted.forward([0.5, 0.5, 0.0], seed=[0.0, math.nan, 0, 0, 0])


def test_inputs_not_mutated(assisted):
    rho = np.array([0.8, 0.9, 0.1])
    seed = assisted.forward(rho) + 0.01
    seed_copy, rho_copy = seed.copy(), rho.copy()
    assisted.forward(rho, seed=seed)
    np.testing.assert_array_equal(seed, seed_copy)
    np.testing.assert_array_equal(rho, rho_copy)


def test_pose_angles_read_off_a_configuration(assisted):
    from pkm.paper.analytic import gammas as gam

    for rho in sample_working_configurations(assisted.design, 10, rng):
        q = assisted.forward(rho)
        C = forward_c(assisted.design, rho[0], rho[1])
        np.testing.assert_allclose(assisted.pose_angles(q), gam(assisted.design, rho[0], rho[1], C), atol=1e-12)
    from pkm.paper.robot import pose_angles

    with pytest.raises(PkmError):
        pose_angles(pkm.load("fivebar"), [0.0] * 4)


# -- generic forward kinematics (issue 11) ----------------------------------------------------------------


import pinocchio as pin  # noqa: E402

from pkm.describe.fivebar import FiveBar  # noqa: E402
from pkm.errors import PkmWarning  # noqa: E402

from . import closed_fixtures as F  # noqa: E402


def _fixture(tmp_path, name, *args):
    return F.load(tmp_path, name, *args)


def test_bundled_fivebar_closes_at_every_reachable_pair_and_matches_the_analytic_fk():
    fb, robot = FiveBar(), pkm.load("fivebar")
    n = 0
    for q1 in np.linspace(-math.pi, math.pi, 29):
        for q2 in np.linspace(-math.pi, math.pi, 29):
            try:
                modes = [fb.forward(q1, q2, m) for m in (1, -1)]
            except UnreachableError:
                with pytest.raises(UnreachableError):
                    robot.forward([q1, q2])
                continue
            e1, e2 = fb.elbows(q1, q2)
            if fb.l2**2 - float((e2 - e1) @ (e2 - e1)) / 4 < 1e-4:  # the two modes merge: singular
                continue
            q = robot.forward([q1, q2])
            assert np.linalg.norm(robot.constraint_residual(q)) <= 1e-10
            P = robot.frame_position(q, "tool")[:2]
            assert min(np.abs(P - m).max() for m in modes) <= 1e-9
            n += 1
    assert n > 500
    q = robot.forward([0.0, 0.0])  # refused before the damped solver
    np.testing.assert_allclose(robot.frame_position(q, "tool")[:2], fb.forward(0.0, 0.0, +1), atol=1e-10)


@pytest.mark.parametrize("mode", [1, -1])
def test_fivebar_seed_picks_the_assembly_mode(mode):
    fb, robot = FiveBar(), pkm.load("fivebar")
    for q1, q2 in ((0.3, 1.2), (1.0, 2.0), (-0.5, 0.4)):
        P = fb.forward(q1, q2, mode)
        p1, p2 = fb.passive_angles(q1, q2, P)
        seed = np.array([q1, p1 + 0.1, q2, p2 - 0.1])
        q = robot.forward([q1, q2], seed=seed)
        np.testing.assert_allclose(robot.frame_position(q, "tool")[:2], P, atol=1e-10)


@pytest.mark.parametrize("name", ["coaxial_fivebar", "rssr", "floating_fourbar_mjcf", "floating_leg_mjcf"])
def test_fixtures_close_from_the_neutral_configuration(tmp_path, name):
    robot = _fixture(tmp_path, name)
    for a in (np.zeros(len(robot.actuated)), np.full(len(robot.actuated), 0.1)):
        q = robot.forward(a)
        assert np.linalg.norm(robot.constraint_residual(q)) <= 1e-10


def test_minimum_norm_steps_leave_idle_motions_where_the_seed_put_them(tmp_path):
    robot = _fixture(tmp_path, "coaxial_fivebar")
    m = robot.model
    i1, i2 = (m.joints[m.getJointId(n)].idx_q for n in ("e1", "e2"))
    q0 = robot.forward([0.2, 0.4])
    spun = q0.copy()
    spun[[i1, i2]] += 0.7  # an idle motion: still closed
    assert np.linalg.norm(robot.constraint_residual(spun)) <= 1e-12
    np.testing.assert_array_equal(robot.forward([0.2, 0.4], seed=spun), spun)
    q = robot.forward([0.21, 0.41], seed=spun)  # a nearby closure: the spin is not undone
    assert np.linalg.norm(robot.constraint_residual(q)) <= 1e-10
    assert abs((q[i1] + q[i2]) - (spun[i1] + spun[i2])) < 0.05
    assert abs((q[i1] + q[i2]) - (q0[i1] + q0[i2])) > 1.0


def test_passive_limits_are_respected(tmp_path):
    free = _fixture(tmp_path, "rssr")
    i = free.model.joints[free.model.getJointId("rocker_joint")].idx_q
    angles = set()
    for seed_angle in (-0.6, 0.6):
        seed = pin.neutral(free.model)
        seed[i] = seed_angle
        angles.add(round(float(free.forward([0.0], seed=seed)[i]), 6))
    assert len(angles) == 2 and all(abs(abs(a) - 0.586) < 0.01 for a in angles)  # two assembly modes, +-0.586
    limited = _fixture(tmp_path / "l", "rssr", (0.2, 1.5))
    for _ in range(3):
        q = limited.forward([0.0])  # the neutral seed (0) lies outside: restarts inside the limits
        assert 0.2 <= q[i] <= 1.5 and np.linalg.norm(limited.constraint_residual(q)) <= 1e-10
    neither = _fixture(tmp_path / "n", "rssr", (0.7, 1.5))
    with pytest.raises(UnreachableError, match=r"passive joint 'rocker_joint' at .* outside its limits \[0.7, 1.5\]"):
        neither.forward([0.0])


def test_infinite_and_zero_zero_limits_never_break(tmp_path):
    robot = _fixture(tmp_path, "coaxial_fivebar")  # every joint <limit> without lower/upper: [0, 0]
    m = robot.model
    assert np.all(np.isinf(m.lowerPositionLimit)) and np.all(np.isinf(m.upperPositionLimit))  # loader: no limit
    q = robot.forward([2.5, -2.0])
    assert np.isfinite(q).all() and np.linalg.norm(robot.constraint_residual(q)) <= 1e-10
    lo, hi = m.lowerPositionLimit.copy(), m.upperPositionLimit.copy()
    m.lowerPositionLimit, m.upperPositionLimit = np.zeros(m.nq), np.zeros(m.nq)  # [0, 0] kept as the URDF reads
    try:
        with pytest.warns(PkmWarning, match="idle"):
            r2 = pkm.ClosedLoopRobot(m, robot.constraint_models, robot.spec, robot.urdf_xml, source="zero")
        q = r2.forward([2.5, -2.0])
        assert np.isfinite(q).all() and np.linalg.norm(r2.constraint_residual(q)) <= 1e-10
    finally:
        m.lowerPositionLimit, m.upperPositionLimit = lo, hi


def test_floating_base_pose_is_an_input(tmp_path):
    robot = _fixture(tmp_path, "floating_fourbar_mjcf")
    assert robot.floating
    q0 = robot.forward([0.3])
    np.testing.assert_array_equal(q0[:7], [0, 0, 0, 0, 0, 0, 1])
    M = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 1.0), np.array([1.0, -2.0, 0.5]))
    for pose in (M, pin.SE3ToXYZQUAT(M), list(pin.SE3ToXYZQUAT(M))):
        q = robot.forward([0.3], base_pose=pose)
        np.testing.assert_allclose(q[:7], pin.SE3ToXYZQUAT(M), atol=1e-15)
        np.testing.assert_allclose(q[7:], q0[7:], atol=1e-9)  # the mechanism does not care where its base is
        np.testing.assert_allclose(
            robot.frame_position(q, "coupler_end", "base"), robot.frame_position(q0, "coupler_end", "base"), atol=1e-9
        )
    for bad, match in (
        ([0.0] * 6, "7 numbers"),
        ([0, 0, 0, 0, 0, 0, 2.0], "norm 1"),
        ([0, 0, math.nan, 0, 0, 0, 1.0], "non-finite"),
        ("abc", "numbers"),
    ):
        with pytest.raises(PkmError, match=match):
            robot.forward([0.3], base_pose=bad)
    with pytest.raises(PkmError, match="fixed base"):
        pkm.load("fivebar").forward([0.0, 0.0], base_pose=pin.SE3.Identity())


@pytest.mark.parametrize(
    "kw",
    [
        {"max_iter": 2.5},
        {"max_iter": 0},
        {"max_iter": True},
        {"max_iter": "5"},
        {"max_iter": 10**9},
        {"tol": -1.0},
        {"tol": math.nan},
        {"tol": "1e-12"},
    ],
)
def test_bad_solver_options(assisted, kw):
    with pytest.raises(PkmError, match="max_iter|tol"):
        assisted.forward([0.8, 0.9, 0.0], **kw)


@pytest.mark.parametrize("bad", [[0.8 + 1e-3j, 0.9, 0.0], np.array([0.8, 0.9, 0.0]) * (1 + 0j)])
def test_complex_inputs_are_refused_not_truncated(assisted, bad):
    with pytest.raises(PkmError, match="complex"):
        assisted.forward(bad)
    q = assisted.forward([0.8, 0.9, 0.0])
    with pytest.raises(PkmError, match="complex"):
        assisted.forward([0.8, 0.9, 0.0], seed=q + 0j)


def test_fast_two_passive_iteration_is_the_reference_iteration_bit_for_bit(assisted):
    """The Python-float solve of two-passive robots (_attempt2) takes the same steps as the
    general Levenberg-Marquardt loop (_attempt), from near and far seeds, closing or not."""
    from pkm.core.forward import _attempt, _attempt2

    assert assisted._fast2 and assisted.buffers().errors is not None
    rng = np.random.default_rng(3)
    b = assisted.buffers()
    for _ in range(40):
        a = [rng.uniform(0.3, 1.4), rng.uniform(0.3, 1.4), rng.uniform(-1, 1)]
        q = pin.neutral(assisted.model)
        q[assisted.actuated_idx_q] = a
        q[assisted.passive_idx_v] = rng.uniform(-3, 3, 2)
        for max_iter in (1, 3, 100):
            q1, f1 = _attempt(assisted, q.copy(), 1e-24, max_iter, b)
            q2, f2 = _attempt2(assisted, q.copy(), 1e-24, max_iter, b)
            assert f1 == f2 and np.array_equal(q1, q2)


def test_fast_path_of_forward_is_the_general_path_bit_for_bit(assisted):
    """robot.forward's fast path for plain inputs (float64 arrays, lists of floats) returns
    what the general path (taken for a numpy tol) returns: near and far seeds, the default
    seed, a seed one turn away (the passive joints brought back by 2 pi), few iterations."""
    from pkm.core.forward import _fast_inputs

    assert _fast_inputs(assisted) is not None
    rng = np.random.default_rng(11)
    general_tol = np.float64(1e-12)  # not a float: the fast path does not apply
    turn = np.zeros(assisted.model.nq)
    turn[assisted.passive_idx_v] = 2 * math.pi
    for _ in range(30):
        a = np.array([rng.uniform(0.5, 1.2), rng.uniform(0.5, 1.2), rng.uniform(-1, 1)])
        q0 = assisted.forward(a)
        for seed in (None, q0 + 0.01 * rng.standard_normal(q0.size), q0 + turn):
            ref = assisted.forward(a, seed=seed, tol=general_tol)
            for values in (a, a.tolist()):
                assert np.array_equal(assisted.forward(values, seed=seed), ref)
        for max_iter in (1, 2):
            seed = q0.copy()
            seed[assisted.passive_idx_v] += 0.3
            try:
                ref = assisted.forward(a, seed=seed, max_iter=max_iter, tol=general_tol)
            except UnreachableError as e:
                with pytest.raises(UnreachableError, match=re.escape(str(e))):
                    assisted.forward(a, seed=seed, max_iter=max_iter)
            else:
                assert np.array_equal(assisted.forward(a, seed=seed, max_iter=max_iter), ref)


def test_fast_path_of_forward_refuses_what_the_general_path_refuses(assisted):
    q = assisted.forward([0.8, 0.9, 0.0])
    bad_seed = q.copy()
    bad_seed[assisted.actuated_idx_q[0]] = np.nan  # replaced by the actuated value, still refused
    with pytest.raises(PkmError, match="non-finite"):
        assisted.forward(np.array([0.8, 0.9, 0.0]), seed=bad_seed)
    for bad in ([0.8, np.inf, 0.0], np.array([0.8, np.nan, 0.0]), [0.8, True, 0.0]):
        with pytest.raises(PkmError):
            assisted.forward(bad, seed=q)
    with pytest.raises(JointLimitError):
        assisted.forward(np.array([0.8, 0.9, 5.0]), seed=q)
