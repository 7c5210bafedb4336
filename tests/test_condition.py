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
