"""The paper's three cases (docs/model.md section 6): printed matrices, kappa, joint values, by both methods."""

import math

import numpy as np
import pytest

import pkm
from pkm.reproduction.cases import case, cases

PRINTED = {
    1: ([45, 45, 45], 1.0, [[-0.7071, 0.7071, 0], [-0.7071, -0.7071, -1]], 1.4142),
    2: ([45, 32.3049, 32.3049], 0.7559, [[-0.9127, 0.9127, 0], [-0.5771, -0.5771, -1]], 1.0),
    3: ([60, 30, 30], 0.5774, [[-0.8660, 0.8660, 0], [-0.5, -0.5, -1]], 1.0),
}


@pytest.mark.parametrize("n", [1, 2, 3])
def test_closed_form_reproduces_printed_numbers(n):
    gam, rho, J, k = PRINTED[n]
    c = case(n)
    np.testing.assert_allclose(c.gamma_deg, gam, atol=5e-5)
    # the paper prints rho = 0.7559 for case 2; sin(32.3049 deg)/sin(45 deg) = 0.75579
    assert c.rho[0] == pytest.approx(rho, abs=1.5e-4) and c.rho[1] == pytest.approx(c.rho[0], abs=1e-12)
    np.testing.assert_array_equal(np.round(c.J_op, 4) + 0.0, J)
    assert round(c.kappa_op, 4) == k


@pytest.mark.parametrize("n", [1, 2, 3])
def test_generic_method_reproduces_printed_numbers(n):
    gam, rho, J, k = PRINTED[n]
    c = case(n)
    robot = pkm.load_design(c.design)
    q = robot.forward(c.rho)
    Jg = robot.jacobian(q)
    np.testing.assert_array_equal(np.round(Jg, 4) + 0.0, J)
    assert round(pkm.kappa(Jg), 4) == k
    np.testing.assert_allclose(Jg, c.J_op, atol=1e-12)


def test_case1_is_isotropic_for_the_orthoglide_only():
    c = case(1)
    assert c.kappa_o == pytest.approx(1.0, abs=1e-12)
    assert c.kappa_op == pytest.approx(math.sqrt(2), abs=1e-12)


def test_case3_each_actuator_moves_C_along_its_axis_at_its_speed():
    """Columns of J_op are r1, r2 and -r3 (relative motion), unit vectors; the actuator
    axes r1, r2, r3 are 120 deg apart. (The columns themselves are not all 120 deg apart:
    -r3 is 60 deg from r1 and r2.) K = J J^T = 3/2 I."""
    c = case(3)
    J = c.J_op
    g1 = c.design.gamma1
    r1, r2, r3 = np.array([-math.sin(g1), -math.cos(g1)]), np.array([math.sin(g1), -math.cos(g1)]), np.array([0, 1.0])
    np.testing.assert_allclose(J, np.column_stack([r1, r2, -r3]), atol=1e-12)
    for a, b in ((r1, r2), (r2, r3), (r1, r3)):
        assert a @ b == pytest.approx(-0.5, abs=1e-12)
    np.testing.assert_allclose(J @ J.T, 1.5 * np.eye(2), atol=1e-12)


def test_case_numbers():
    assert [c.number for c in cases()] == [1, 2, 3]
    for bad in (0, 4, "x", 2.5):
        with pytest.raises(pkm.PkmError):
            case(bad)
