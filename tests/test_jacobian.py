"""Generic J_op (Pinocchio constraint Jacobians) against the closed form and finite differences."""

import math

import numpy as np
import pytest

import pkm
from pkm import PkmError, SingularityError, UnreachableError
from pkm.paper.analytic import forward_c, gammas
from pkm.paper.closed_form import J_op

from .conftest import sample_working_configurations

rng = np.random.default_rng(3)


def _random_pairs(n):
    pairs = []
    for _ in range(n // 5):
        d = pkm.Design(rng.uniform(math.radians(15), math.radians(75)), rng.uniform(-math.pi, math.pi))
        for rho in sample_working_configurations(d, 5, rng, margin=0.05):
            pairs.append((d, rho))
    return pairs


def test_generic_equals_closed_form_at_200_random_pairs():
    pairs = _random_pairs(200)
    assert len(pairs) >= 200
    worst = 0.0
    cache = {}
    for d, rho in pairs:
        r = cache.get(d) or cache.setdefault(d, pkm.load_design(d))
        q = r.forward(rho)
        C = forward_c(d, rho[0], rho[1])
        g2, g3 = gammas(d, rho[0], rho[1], C)
        worst = max(worst, float(np.max(np.abs(r.jacobian(q) - J_op(d.gamma1, g2, g3)))))
    assert worst <= 1e-9, worst


def _tool_on_table(robot, rho, seed):
    q = robot.forward(rho, seed=seed)
    return robot.frame_position(q, "tool", "table")


def test_generic_equals_finite_differences_of_closed_loop_fk(assisted):
    h = 1e-6
    for rho in sample_working_configurations(assisted.design, 20, rng, margin=0.1):
        q = assisted.forward(rho)
        J = assisted.jacobian(q, rows="xyz")
        cols = []
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            if not (assisted.lower[k] <= rho[k] - h and rho[k] + h <= assisted.upper[k]):
                continue
            cols.append((k, (_tool_on_table(assisted, rho + e, q) - _tool_on_table(assisted, rho - e, q)) / (2 * h)))
        for k, col in cols:
            np.testing.assert_allclose(J[:, k], col, atol=1e-7)
        assert abs(J[2]).max() < 1e-14  # planar motion


def test_world_reference_and_orthoglide(assisted, orthoglide):
    rho = [0.8, 0.7, 0.4]
    q = assisted.forward(rho)
    Jw = assisted.jacobian(q, reference="world")
    # in the world, C moves with the sliders only: the rho3 column is zero
    np.testing.assert_allclose(Jw[:, 2], 0.0, atol=1e-14)
    R = np.array([[math.sin(math.pi / 4), math.cos(math.pi / 4)], [-math.cos(math.pi / 4), math.sin(math.pi / 4)]])
    np.testing.assert_allclose(R.T @ Jw[:, :2], assisted.jacobian(q)[:, :2], atol=1e-12)
    qo = orthoglide.forward(rho[:2])
    np.testing.assert_allclose(orthoglide.jacobian(qo), assisted.jacobian(q)[:, :2], atol=1e-12)


def test_full_twist_rows(assisted):
    q = assisted.forward([0.8, 0.7, 0.4])
    Jf = assisted.jacobian(q, rows="full")
    assert Jf.shape == (6, 3)
    np.testing.assert_allclose(Jf[:2], assisted.jacobian(q), atol=1e-14)
    np.testing.assert_allclose(Jf[2:5], 0.0, atol=1e-14)  # planar: no z, no roll/pitch


def test_rotation_rate_of_the_tool_by_finite_differences(assisted):
    """The angular row of the full twist is d(angle of AC)/d(rho)."""
    rho = np.array([0.8, 0.7, 0.4])
    q = assisted.forward(rho)
    Jf = assisted.jacobian(q, rows="full")
    h = 1e-6
    for k in range(2):
        e = np.zeros(3)
        e[k] = h
        dq = (assisted.forward(rho + e, seed=q) - assisted.forward(rho - e, seed=q)) / (2 * h)
        assert Jf[5, k] == pytest.approx(dq[1], abs=1e-7)  # tool yaw = joint_A angle (+ const)


def _closed_q(d, rho1, rho2, C):
    """Full configuration of the bundled assets' tree placing C (world) for sliders rho1, rho2."""
    from pkm.paper.seed import _signed_angle
    from pkm.paper.frames import slider_axes_world

    r1, r2, _ = slider_axes_world(d)
    q = np.zeros(5)
    q[[0, 2]] = rho1, rho2
    q[1] = _signed_angle(-r1, C - rho1 * r1)
    q[3] = _signed_angle(-r2, C - rho2 * r2)
    return q


def test_parallel_singularity_raises(assisted):
    """Links AC and BC aligned (|AB| = 2L, C the midpoint): J_op does not exist."""
    from pkm.paper.frames import slider_axes_world

    d = assisted.design
    r1, r2, _ = slider_axes_world(d)
    rho1 = 1.2
    rho2 = math.sqrt(4 - rho1**2)  # orthogonal slider axes: |AB|^2 = rho1^2 + rho2^2
    q = _closed_q(d, rho1, rho2, (rho1 * r1 + rho2 * r2) / 2)
    assert np.linalg.norm(assisted.constraint_residual(q)) < 1e-12
    with pytest.raises(SingularityError, match="parallel") as e:
        assisted.jacobian(q)
    assert e.value.kind == "parallel"


def test_q_that_does_not_close_is_refused(assisted):
    q = assisted.forward([0.8, 0.7, 0.0])
    q[1] += 0.1
    with pytest.raises(UnreachableError, match="does not close"):
        assisted.jacobian(q)


def test_bad_arguments(assisted):
    q = assisted.forward([0.8, 0.7, 0.0])
    with pytest.raises(PkmError, match="unknown frame 'nope'"):
        assisted.jacobian(q, frame="nope")
    with pytest.raises(PkmError, match="rows"):
        assisted.jacobian(q, rows="xz")
    with pytest.raises(PkmError):
        assisted.jacobian(q[:3])
    q_copy = q.copy()
    assisted.jacobian(q)
    np.testing.assert_array_equal(q, q_copy)


def test_serial_singularity_gives_infinite_kappa():
    """At a serial singularity (AC perpendicular to its slider) J_op exists, kappa_o blows up,
    and the table column keeps J_op full rank. With the paper's limits (rho2 >= 0) this is
    not reachable in the working mode, so rho2 may go negative here."""
    from pkm.paper.analytic import joint_values_from_gammas

    d = pkm.Design(rho_limits=((0, 1.5), (-1.5, 1.5), (-1, 1)))
    robot = pkm.load_design(d)
    g3 = d.gamma1 - math.pi / 2  # cos(gamma1 - gamma3) = 0
    found = None
    for g2 in np.radians(np.linspace(46, 134, 89)):
        rho1, rho2 = joint_values_from_gammas(d, g2, g3)
        if 0 < rho1 < 1.5 and -1.5 < rho2 < 1.5:
            found = (float(rho1), float(rho2))
            break
    assert found, "no serial-singular configuration within the limits"
    q = robot.forward([found[0], found[1], 0.0])
    J = robot.jacobian(q)
    assert np.abs(J[:, 0]).max() < 1e-9
    assert pkm.kappa(J[:, :2]) > 1e8
    assert pkm.kappa(J) < 1e3


def test_rotating_reference_frame_against_finite_differences():
    """The general relative-velocity path (reference frame that rotates): five-bar tool seen from prox_1."""
    from pkm.describe.fivebar import FiveBar

    r = pkm.load("fivebar")
    fb = FiveBar()
    q1, q2 = 1.9, 1.2
    P = fb.forward(q1, q2, +1)
    p1, p2 = fb.passive_angles(q1, q2, P)
    q = r.forward([q1, q2], seed=[q1, p1, q2, p2])
    J = r.jacobian(q, frame="tool", reference="prox_1", rows="full")
    h = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        qp = r.forward(np.array([q1, q2]) + e, seed=q)
        qm = r.forward(np.array([q1, q2]) - e, seed=q)
        fd = (r.frame_position(qp, "tool", "prox_1") - r.frame_position(qm, "tool", "prox_1")) / (2 * h)
        np.testing.assert_allclose(J[:3, k], fd, atol=1e-7)
    # relative rotation rate about z: d(angle of dist_1 relative to prox_1)/dq = dp1/dq
    dp = (r.forward([q1 + h, q2], seed=q)[1] - r.forward([q1 - h, q2], seed=q)[1]) / (2 * h)
    assert J[5, 0] == pytest.approx(dp, abs=1e-7)
