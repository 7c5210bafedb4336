"""Condition maps and the Orthoglide's isotropic continuum."""

import math

import numpy as np
import pytest

from pkm import Design
from pkm.paper.closed_form import J_o, J_op, kappa
from pkm.reproduction.condition import condition_map, isotropic_continuum


@pytest.fixture(scope="module")
def kmap():
    return condition_map(Design(), 201)


def test_map_values_equal_closed_form_at_samples(kmap):
    idx = np.argwhere(kmap.inside)[::97]
    for i, j in idx:
        g2, g3 = kmap.gamma2[i, j], kmap.gamma3[i, j]
        assert kmap.kappa_op[i, j] == pytest.approx(kappa(J_op(math.pi / 4, g2, g3)), rel=1e-9)
        assert kmap.kappa_o[i, j] == pytest.approx(kappa(J_o(math.pi / 4, g2, g3)), rel=1e-9)
    assert np.all(np.isnan(kmap.kappa_op[~kmap.inside]))
    assert np.nanmin(kmap.kappa_op) >= 1.0 and np.nanmin(kmap.kappa_o) >= 1.0


def test_isotropic_continuum_is_the_segment_y_equals_minus_x(kmap):
    seg = isotropic_continuum(kmap)
    assert seg is not None
    assert abs(seg.angle_deg) == pytest.approx(45.0, abs=1e-6)
    assert seg.max_offset < 1e-9
    # analytic: AC perpendicular to BC -> C = ((rho2 - rho1)/2, (rho1 - rho2)/2), |x| <= sqrt(2)/2
    np.testing.assert_allclose(seg.points[:, 0] + seg.points[:, 1], 0.0, atol=1e-9)
    assert seg.length == pytest.approx(2.0, abs=0.05)
    # the links are perpendicular there
    for x, y in seg.points[::20]:
        from pkm.paper.analytic import gammas, inverse_rho

        rho = inverse_rho(Design(), np.array([x, y]))
        g2, g3 = gammas(Design(), rho[0], rho[1], np.array([x, y]))
        assert math.degrees(g2 + g3) == pytest.approx(90.0, abs=1e-6)


def test_no_continuum_for_other_designs():
    assert isotropic_continuum(condition_map(Design.from_degrees(60, 45), 101)) is None


def _scalar_kappa_o(design, x, y):
    """kappa_o at C = (x, y) by the scalar closed form (inf outside W_o), independent of the batch path."""
    from pkm.paper.analytic import gammas, inverse_rho
    from pkm.paper.closed_form import J_o, kappa

    C = np.array([x, y])
    try:
        rho = inverse_rho(design, C)
    except Exception:
        return np.inf
    (lo1, hi1), (lo2, hi2) = design.rho_limits[:2]
    if not (np.all(np.isfinite(rho)) and lo1 <= rho[0] <= hi1 and lo2 <= rho[1] <= hi2):
        return np.inf
    g2, g3 = gammas(design, rho[0], rho[1], C)
    if math.sin(g2 + g3) <= 0:
        return np.inf
    return kappa(J_o(design.gamma1, float(g2), float(g3)))


@pytest.mark.parametrize("design, res", [(Design(), 201), (Design.from_degrees(45, 30, 1.2), 151)])
def test_vectorised_search_equals_an_independent_scalar_search(design, res):
    from scipy.optimize import minimize_scalar

    km = condition_map(design, res)
    seg = isotropic_continuum(km)
    assert seg is not None and len(seg.points) >= 10
    dy = km.y[1] - km.y[0]
    k = np.where(km.inside, km.kappa_o, np.inf)
    for x, y in seg.points:
        j = int(np.argmin(np.abs(km.x - x)))
        y0 = km.y[int(np.argmin(k[:, j]))]
        r = minimize_scalar(
            lambda t, x=x: _scalar_kappa_o(design, x, t),
            bounds=(y0 - dy, y0 + dy),
            method="bounded",
            options={"xatol": 1e-12},
        )
        assert r.fun <= 1 + 1e-6  # kappa_o has a cusp at 1: Brent stops a few 1e-9 m away
        assert y == pytest.approx(r.x, abs=1e-6)
    # every column the scalar search finds isotropic is in the vectorised result
    cols = np.nonzero(np.min(k, axis=0) <= 1.05)[0]
    found = set(np.round(seg.points[:, 0], 12))
    for j in cols[::7]:
        y0 = km.y[int(np.argmin(k[:, j]))]
        r = minimize_scalar(
            lambda t, j=j: _scalar_kappa_o(design, km.x[j], t),
            bounds=(y0 - dy, y0 + dy),
            method="bounded",
            options={"xatol": 1e-12},
        )
        if r.fun <= 1 + 1e-6:
            assert round(float(km.x[j]), 12) in found


def test_golden_min_columns_matches_scipy_per_column():
    from scipy.optimize import minimize_scalar

    from pkm.reproduction.condition import golden_min_columns

    rng = np.random.default_rng(3)
    t = rng.uniform(-1, 1, 50)
    w = rng.uniform(0.5, 3, 50)

    def f(y):  # a different quartic per column, inf left of t - 0.3 (a domain edge)
        return np.where(y < t - 0.3, np.inf, w * (y - t) ** 2 + (y - t) ** 4)

    y = golden_min_columns(f, t - 0.35, t + 0.9)
    for k in range(t.size):
        r = minimize_scalar(
            lambda s, k=k: float(f(np.full(t.size, s))[k]),
            bounds=(t[k] - 0.29, t[k] + 0.9),
            method="bounded",
            options={"xatol": 1e-12},
        )
        assert y[k] == pytest.approx(r.x, abs=1e-6)
        assert y[k] == pytest.approx(t[k], abs=1e-6)
