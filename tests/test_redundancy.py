"""Redundancy resolution (eq. 7)."""

import numpy as np
import pytest

from pkm import PkmError, SingularityError
from pkm.analysis.redundancy import (
    hold_table_z,
    kappa_gradient_z,
    least_norm_rates,
    null_space_projector,
    resolve_rates,
)
from pkm.reproduction.cases import case

rng = np.random.default_rng(6)


def _jjt_inverse(J):
    """(J J^T)^-1 of a 2 x 3 J, the 2 x 2 inverse written out (no numpy solver or pinv)."""
    a, b, d = J[0] @ J[0], J[0] @ J[1], J[1] @ J[1]
    return np.array([[d, -b], [-b, a]]) / (a * d - b * b)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_identities(n):
    J = case(n).J_op
    P = null_space_projector(J)
    np.testing.assert_allclose(J @ P, 0.0, atol=1e-14)
    np.testing.assert_allclose(P @ P, P, atol=1e-14)
    for _ in range(10):
        t, z = rng.normal(size=2), rng.normal(size=3)
        r = resolve_rates(J, t, z)
        np.testing.assert_allclose(J @ r, t, atol=1e-12)
        ln = least_norm_rates(J, t)
        assert np.linalg.norm(ln) <= np.linalg.norm(r) + 1e-12
        # the minimum-norm solution J^T (J J^T)^-1 t, and the projector I - J^T (J J^T)^-1 J, by hand
        np.testing.assert_allclose(ln, J.T @ _jjt_inverse(J) @ t, atol=1e-13)
        np.testing.assert_allclose(resolve_rates(J, t), J.T @ _jjt_inverse(J) @ t, atol=1e-13)
    np.testing.assert_allclose(P, np.eye(3) - J.T @ _jjt_inverse(J) @ J, atol=1e-13)


def test_least_norm_is_orthogonal_to_the_null_space():
    J = case(2).J_op
    n = np.linalg.svd(J)[2][-1]
    assert abs(least_norm_rates(J, [0.3, -0.2]) @ n) < 1e-14


def test_hold_table_still():
    J = case(1).J_op
    t = np.array([0.1, 0.2])
    r = resolve_rates(J, t, hold_table_z(J, t))
    assert abs(r[2]) < 1e-14
    np.testing.assert_allclose(J @ r, t, atol=1e-14)
    # equals the Orthoglide alone: rho12 = J_o^-1 t
    np.testing.assert_allclose(r[:2], np.linalg.solve(J[:, :2], t), atol=1e-12)


def test_kappa_gradient_steers_down():
    from pkm import Design, load_design

    robot = load_design(Design())
    from pkm.paper.closed_form import kappa

    def k(rho):
        return kappa(robot.jacobian(robot.forward(rho)))

    rho = np.array([0.9, 0.6, 0.0])
    J = robot.jacobian(robot.forward(rho))
    z = kappa_gradient_z(k, rho)
    r = resolve_rates(J, [0.0, 0.0], z)  # pure self-motion
    assert k(rho + 1e-3 * r) < k(rho)


def test_bad_input():
    with pytest.raises(PkmError):
        resolve_rates(np.ones((3, 2)), [1, 2, 3])
    with pytest.raises(PkmError):
        resolve_rates(case(1).J_op, [1.0, np.nan])
    with pytest.raises(SingularityError):
        resolve_rates(np.array([[1.0, 0, 0], [2.0, 0, 0]]), [1, 2])
