"""Closed form (eqs. 11-14) against an independent build from the unit vectors and the paper's numbers."""

import math

import numpy as np
import pytest

from pkm.paper import closed_form as cf


def _from_vectors(g1, g2, g3):
    """A_op and B_op built from dot products of r1..r5 (docs/model.md section 3), solved numerically."""
    s1, c1 = math.sin(g1), math.cos(g1)
    r1, r2, r3 = np.array([-s1, -c1]), np.array([s1, -c1]), np.array([0.0, 1.0])
    r4 = np.array([math.sin(g3), math.cos(g3)])
    r5 = np.array([-math.sin(g2), math.cos(g2)])
    A = np.array([r4, r5])
    B = np.array([[r1 @ r4, 0.0, -(r3 @ r4)], [0.0, r2 @ r5, -(r3 @ r5)]])
    return A, B, np.linalg.solve(A, B)


@pytest.mark.parametrize("k", range(50))
def test_A_B_J_match_vector_construction(k):
    rng = np.random.default_rng(k)  # one generator per case: the same angles whatever runs first
    g1 = rng.uniform(0.1, 1.4)
    g2, g3 = rng.uniform(-1.2, 1.5, size=2)
    if abs(math.sin(g2 + g3)) < 0.05:
        g3 += 0.3
    A, B, J = _from_vectors(g1, g2, g3)
    np.testing.assert_allclose(cf.A_op(g2, g3), A, atol=1e-14)
    np.testing.assert_allclose(cf.B_op(g1, g2, g3), B, atol=1e-14)
    np.testing.assert_allclose(cf.J_op(g1, g2, g3), J, atol=1e-12)
    np.testing.assert_allclose(cf.J_o(g1, g2, g3), np.linalg.solve(A, B[:, :2]), atol=1e-12)


def _cramer(A, B):
    """A^-1 B by Cramer's rule, written out (no numpy solver)."""
    (a, b), (c, d) = A
    det = a * d - b * c
    return (
        np.array([[d * B[0][j] - b * B[1][j] for j in range(3)], [a * B[1][j] - c * B[0][j] for j in range(3)]]) / det
    )


def test_row_order_does_not_matter():
    """J_op vs A^-1 B of the unit-vector build, by Cramer's rule, in the code's row order (AC, BC)
    and in the paper's (BC, AC)."""
    g1, g2, g3 = 0.8, 0.4, 0.6
    A, B, _ = _from_vectors(g1, g2, g3)
    np.testing.assert_allclose(_cramer(A, B), cf.J_op(g1, g2, g3), atol=1e-14)
    np.testing.assert_allclose(_cramer(A[::-1], B[::-1]), cf.J_op(g1, g2, g3), atol=1e-14)


def test_third_column_is_minus_r3():
    rng = np.random.default_rng(1)
    g = rng.uniform(0.1, 1.0, size=(20, 3))
    J = cf.J_op(g[:, 0], g[:, 1], g[:, 2])
    np.testing.assert_allclose(J[:, :, 2], np.tile([0.0, -1.0], (20, 1)), atol=1e-12)


def test_broadcasting_matches_loop():
    rng = np.random.default_rng(2)
    g = rng.uniform(0.1, 1.0, size=(7, 3))
    J = cf.J_op(g[:, 0], g[:, 1], g[:, 2])
    for i in range(7):
        np.testing.assert_array_equal(J[i], cf.J_op(*g[i]))


def test_kappa_against_the_eigenvalues_of_J_Jt_and_K():
    """kappa of a 2 x 3 J vs sqrt(lmax / lmin) of J J^T, its eigenvalues from the 2 x 2 trace and
    determinant written out here (no SVD, no numpy eigensolver)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        J = rng.normal(size=(2, 3))
        a, b, d = J[0] @ J[0], J[0] @ J[1], J[1] @ J[1]
        t, det = a + d, a * d - b * b
        root = math.sqrt(t * t / 4 - det)
        assert cf.kappa(J) == pytest.approx(math.sqrt((t / 2 + root) / (t / 2 - root)), rel=1e-9)
        lam = np.linalg.eigvalsh(cf.K_matrix(J))
        assert cf.kappa(J) == pytest.approx(math.sqrt(lam[1] / lam[0]), rel=1e-9)


def test_kappa_rank_loss_is_inf():
    assert cf.kappa(np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0]])) > 1e15
    assert cf.kappa(np.zeros((2, 2))) == math.inf


def test_printed_matrices_of_the_paper():
    """Eqs. (19)-(21) and kappa 1.4142, 1, 1 (docs/model.md section 6), signs included."""
    d = math.radians
    J1 = cf.J_op(d(45), d(45), d(45))
    np.testing.assert_array_equal(np.round(J1, 4), [[-0.7071, 0.7071, 0], [-0.7071, -0.7071, -1]])
    assert round(cf.kappa(J1), 4) == 1.4142
    J2 = cf.J_op(d(45), d(32.3049), d(32.3049))
    np.testing.assert_array_equal(np.round(J2, 4), [[-0.9127, 0.9127, 0], [-0.5771, -0.5771, -1]])
    assert round(cf.kappa(J2), 4) == 1.0
    J3 = cf.J_op(d(60), d(30), d(30))
    np.testing.assert_array_equal(np.round(J3, 4), [[-0.8660, 0.8660, 0], [-0.5, -0.5, -1]])
    assert round(cf.kappa(J3), 4) == 1.0


def test_kappa_of_non_finite_J_raises_or_is_nan_when_asked():
    from pkm import PkmError

    J = np.stack([np.full((2, 3), np.nan), np.eye(2, 3)])
    with pytest.raises(PkmError, match="non-finite"):
        cf.kappa(J)
    k = cf.kappa(J, strict=False)
    assert np.isnan(k[0]) and k[1] == 1.0
    for bad in ("abc", np.zeros(3), np.zeros((0, 2))):
        with pytest.raises(PkmError):
            cf.kappa(bad)


def test_strict_closed_form_rejects_nan_and_parallel_singularity():
    from pkm import PkmError, SingularityError

    with pytest.raises(PkmError, match="finite"):
        cf.J_op(0.5, np.nan, 0.3)
    with pytest.raises(SingularityError, match="parallel") as e:
        cf.J_op(0.7, 0.4, -0.4 + 1e-9)
    assert e.value.kind == "parallel"
    J = cf.J_op(0.7, 0.4, -0.4, strict=False)
    assert not np.isfinite(J).all()
    assert np.isfinite(cf.J_op(0.7, 0.4, -0.4 + 1e-6)).all()
