"""Workspaces: convergence under refinement, an independent area, the W_op formula."""

import numpy as np
import pytest

from pkm import Design
from pkm.paper.analytic import forward_c
from pkm.reproduction.workspace import area_by_jacobian, workspace


@pytest.fixture(scope="module")
def grids():
    return {c: workspace(Design(), c) for c in (0.04, 0.02, 0.01)}


def test_area_converges_under_refinement(grids):
    a = [grids[c].W_o.area for c in (0.04, 0.02, 0.01)]
    b = [grids[c].W_op.area for c in (0.04, 0.02, 0.01)]
    assert abs(a[2] - a[1]) < abs(a[1] - a[0]) + 1e-3
    assert abs(a[2] - a[1]) < 5e-3 and abs(b[2] - b[1]) < 1e-2


def test_area_matches_the_jacobian_integral(grids):
    """Independent: integral of |det dC/drho| over the slider box."""
    assert grids[0.01].W_o.area == pytest.approx(area_by_jacobian(Design(), 1000), rel=2e-3)


def test_W_op_formula_holds_within_grid_error(grids):
    from pkm.reproduction.workspace import grid_error

    for c, w in grids.items():
        assert abs(w.formula_error) <= grid_error(Design(), c, w), (c, w.formula_error)
    w = grids[0.01]
    assert w.delta_rho3 == 2.0
    assert w.l_t == pytest.approx(2.0, abs=0.02)
    (xa, ya), (xb, yb) = w.l_t_segment
    assert ya == yb and xb - xa == pytest.approx(w.l_t - 0.01, abs=1e-9)
    assert w.W_o_table.area == pytest.approx(w.W_o.area, rel=5e-3)


def test_sampled_inside_points_are_really_reachable(grids):
    """Every inside cell centre has a working-mode configuration within the limits."""
    w = grids[0.04]
    X, Y = np.meshgrid(w.W_o.x, w.W_o.y)
    P = np.stack([X[w.W_o.mask], Y[w.W_o.mask]], -1)
    from pkm.paper.analytic import inverse_rho

    rho = inverse_rho(Design(), P)
    assert np.all((rho >= 0) & (rho <= 1.5))
    C = forward_c(Design(), rho[:, 0], rho[:, 1])
    np.testing.assert_allclose(C, P, atol=1e-9)


def test_zero_table_travel_gives_W_op_equal_W_o():
    d = Design(rho_limits=((0, 1.5), (0, 1.5), (0.0, 0.0)))
    w = workspace(d, 0.02)
    assert w.W_op.area == pytest.approx(w.W_o_table.area, rel=1e-12)
    assert w.formula_area == pytest.approx(w.W_o.area)
