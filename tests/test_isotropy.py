"""Isotropy (eqs. 14-18): K entries, the design curve, its domain, the two searches."""

import math

import numpy as np
import pytest

from pkm import Design, DesignError
from pkm.paper.closed_form import J_op, K_matrix, kappa
from pkm.reproduction.isotropy import (
    GAMMA2_MAX,
    K_entries,
    eq17_residual,
    find_isotropic_design,
    gamma1_isotropic,
    isotropic_gamma,
    isotropy_residual,
    min_kappa_configuration,
)

rng = np.random.default_rng(4)


def test_K_entries_equal_J_JT():
    g = rng.uniform(0.1, 1.2, size=(100, 3))
    k11, k12, k22 = K_entries(g[:, 0], g[:, 1], g[:, 2])
    K = K_matrix(J_op(g[:, 0], g[:, 1], g[:, 2]))
    np.testing.assert_allclose(k11, K[:, 0, 0], rtol=1e-12)
    np.testing.assert_allclose(k12, K[:, 0, 1], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(k22, K[:, 1, 1], rtol=1e-12)


def test_k12_vanishes_when_gamma2_equals_gamma3():
    g1 = rng.uniform(0.1, 1.4, 50)
    g = rng.uniform(0.05, 1.2, 50)
    np.testing.assert_allclose(K_entries(g1, g, g)[1], 0.0, atol=1e-12)


def test_curve_points_are_isotropic_to_1e_9():
    g = np.linspace(1e-3, GAMMA2_MAX, 500)
    for branch in gamma1_isotropic(g):
        ok = np.isfinite(branch)
        assert ok.sum() >= 499
        J = J_op(branch[ok], g[ok], g[ok])
        K = K_matrix(J)
        tau = 0.5 * (K[:, 0, 0] + K[:, 1, 1])
        err = np.abs(K - tau[:, None, None] * np.eye(2)).max(axis=(1, 2)) / tau
        assert err.max() <= 1e-9
        np.testing.assert_allclose(eq17_residual(branch[ok], g[ok]), 0.0, atol=1e-12)
        assert isotropy_residual(branch[ok], g[ok], g[ok]).max() <= 1e-9


def test_domain_limit():
    assert math.degrees(GAMMA2_MAX) == pytest.approx(32.765, abs=5e-4)
    assert math.cos(2 * GAMMA2_MAX) == pytest.approx(math.sqrt(2) - 1, abs=1e-15)
    gp, gm = gamma1_isotropic(np.array([GAMMA2_MAX + 1e-4, -0.1, 0.0]))
    assert np.all(np.isnan(gp)) and np.all(np.isnan(gm))
    # at the limit both branches meet at gamma1 = gamma
    gp, gm = gamma1_isotropic(GAMMA2_MAX)
    assert gp == pytest.approx(GAMMA2_MAX, abs=1e-6) and gm == pytest.approx(GAMMA2_MAX, abs=1e-6)


def test_isotropic_gamma_of_the_orthoglide():
    assert math.degrees(isotropic_gamma(math.pi / 4)) == pytest.approx(32.3049, abs=5e-5)
    assert math.degrees(isotropic_gamma(math.radians(60))) == pytest.approx(30.0, abs=1e-9)
    with pytest.raises(DesignError):
        isotropic_gamma(math.radians(20))  # below the domain's smallest gamma1 on the + branch


def test_min_kappa_search_lands_on_case_2():
    p = min_kappa_configuration(Design())
    assert math.degrees(p.gamma2) == pytest.approx(32.3049, abs=5e-5)
    assert math.degrees(p.gamma3) == pytest.approx(32.3049, abs=5e-5)
    assert p.kappa_op == pytest.approx(1.0, abs=1e-9)
    assert p.rho[0] == pytest.approx(math.sin(math.radians(32.3049)) / math.sin(math.pi / 4), abs=1e-5)
    # independent: kappa at the found point from the closed form
    assert kappa(J_op(math.pi / 4, p.gamma2, p.gamma3)) == pytest.approx(p.kappa_op, abs=1e-12)


def test_isotropic_design_search_finds_case_3():
    d, g = find_isotropic_design()
    assert d.gamma1_deg == pytest.approx(60.0, abs=1e-9)
    assert math.degrees(g) == pytest.approx(30.0, abs=1e-9)
    J = J_op(d.gamma1, g, g)
    np.testing.assert_allclose(np.linalg.norm(J, axis=0), 1.0, atol=1e-12)
    assert kappa(J) == pytest.approx(1.0, abs=1e-12)
