"""pkm.analysis on the paper's Orthoglide alone, checked against the paper's closed form and the
reproduction's two independent workspace areas (pkm.paper / pkm.reproduction are the references)."""

from __future__ import annotations

import numpy as np
import pytest

import pkm
from pkm.analysis import analyze
from pkm.analysis.sampling import BOUNDARY, SOLVED, UNREACHED
from pkm.paper.analytic import forward_c, gammas
from pkm.paper.closed_form import J_o, kappa
from pkm.paper.design import PRESETS
from pkm.reproduction.workspace import area_by_jacobian, workspace

DESIGN = PRESETS["orthoglide"]
GRID = 50


@pytest.fixture(scope="module")
def robot():
    return pkm.load("orthoglide_2dof")


@pytest.fixture(scope="module")
def result(robot):
    return analyze(robot, "tool", "world", "xy", grid=GRID)


@pytest.fixture(scope="module")
def W_o():
    """W_o of the reproduction by its two methods (slider-space |det J_o| integral, task-space grid)."""
    a, b = area_by_jacobian(DESIGN, 1000), workspace(DESIGN, 0.0025).W_o.area
    assert abs(a - b) < 2e-3  # the two references agree with each other
    return 0.5 * (a + b)


def test_grid_is_cell_centred_inside_the_slider_limits(result):
    g = result.grid
    assert g.shape == (GRID, GRID)
    h = 1.5 / GRID
    np.testing.assert_allclose(g.axes[0], h * (np.arange(GRID) + 0.5), atol=1e-15)
    np.testing.assert_allclose(g.steps, [h, h])


def test_generic_area_equals_W_o_within_the_grid_error(result, W_o):
    err = result.area_error
    assert 0 < err < 0.02 * W_o
    assert result.workspace_area == result.measure == result.occupancy.measure
    assert abs(result.workspace_area - W_o) <= err
    # the |det J| integral is a cross-check where J exists and the map is one-to-one, as here
    assert abs(result.area_jacobian - W_o) <= 0.01 * W_o


@pytest.mark.parametrize("grid", [25, 30, 70])
def test_area_is_within_2_percent_of_W_o_and_its_error_covers_the_difference(robot, W_o, grid):
    a = analyze(robot, "tool", grid=grid, refine=False)
    assert abs(a.workspace_area - W_o) <= min(a.area_error, 0.02 * W_o)
    assert a.area_error < 0.02 * W_o


def test_task_points_and_kappa_equal_the_closed_form_at_every_sample(result):
    ok = result.samples.solved
    rho = result.samples.actuated[ok]
    C = forward_c(DESIGN, rho[:, 0], rho[:, 1])  # analytic circle intersection, working mode
    np.testing.assert_allclose(result.points[ok], C, atol=1e-9)
    g2, g3 = gammas(DESIGN, rho[:, 0], rho[:, 1], C)
    k_ref = kappa(J_o(DESIGN.gamma1, g2, g3))
    k = result.kappa[ok]
    assert np.all(np.isfinite(k)) and k.size > 0.95 * GRID * GRID
    assert np.max(np.abs(k - k_ref) / k_ref) <= 1e-9


def test_boundary_samples_are_where_the_loop_stops_closing(result):
    """Every solved sample closes analytically (|AB| <= 2L); every sample where continuation stopped
    is beyond or within one cell of |AB| = 2L; none is silently dropped."""
    st = result.samples.status
    rho = result.samples.actuated
    ab = np.hypot(rho[:, 0], rho[:, 1])  # |AB| for orthogonal slider axes through O
    h = result.grid.steps[0]
    assert np.all(ab[st == SOLVED] <= 2 * DESIGN.length)
    assert np.sum(st == BOUNDARY) > 0
    # beyond |AB| = 2L, or at the parallel singularity A = B of the corner rho = 0 (passive joints
    # turn fast there: continuation stops rather than risk another assembly mode)
    far = ab[st == BOUNDARY]
    assert np.all((far > 2 * DESIGN.length - 2 * h) | (far < 3 * h))
    assert np.all(ab[st == UNREACHED] > 2 * DESIGN.length)
    assert result.samples.counts()["solved"] + np.sum(st != SOLVED) == GRID * GRID
    assert result.boundary.sum() > 0  # the solved samples next to the boundary are marked


def test_best_configuration_is_isotropic(result):
    best = result.best
    assert abs(best.kappa - 1.0) < 1e-7
    assert best.sample_kappa >= best.kappa
    C = forward_c(DESIGN, best.actuated[0], best.actuated[1])
    np.testing.assert_allclose(result.best_point, C, atol=1e-9)
    g2, g3 = gammas(DESIGN, best.actuated[0], best.actuated[1], C)
    assert abs(float(kappa(J_o(DESIGN.gamma1, g2, g3))) - 1.0) < 1e-7
    # docs/model.md section 5: the Orthoglide's isotropic configurations lie on a segment at 45 deg (y0 = -x0 here)
    assert abs(result.best_point[0] + result.best_point[1]) < 1e-6


def test_gci_is_the_area_weighted_mean_of_inverse_kappa(result):
    """Against an independent quadrature: the reproduction's task-space grid of W_o with the closed-form kappa."""
    from pkm.paper.batch import kappa_points

    ws = workspace(DESIGN, 0.005).W_o
    P = np.stack(np.meshgrid(ws.x, ws.y), -1)
    kp = kappa_points(DESIGN, P)
    inside = kp["inside"]
    ref = float(np.mean(1.0 / kp["kappa_o"][inside]))
    assert result.gci_weighting == "task_measure"
    assert abs(result.gci - ref) < 5e-3


def test_no_singular_sample_inside_the_paper_limits(result):
    assert result.classes.counts() == {"serial": 0, "parallel": 0}
    assert result.classes.passive_rank == 2


def test_cell_tests_give_up_early_with_the_same_decisions(robot, result, monkeypatch):
    """The workspace's cell tests stop their inverse continuation at reach.MIN_FRACTION of the
    segment (cheaper misses): the core's own smallest step (1/4096) reaches no other cell."""
    import pkm.analysis.reach as reach
    from pkm.core.inverse import _MIN_FRACTION

    assert reach.MIN_FRACTION > _MIN_FRACTION
    monkeypatch.setattr(reach, "MIN_FRACTION", _MIN_FRACTION)
    full = analyze(robot, "tool", "world", "xy", grid=GRID)
    a, b = result.occupancy, full.occupancy
    assert a.ik_tried == b.ik_tried and a.ik_tried > a.ik_cells > 0 and a.ik_cells == b.ik_cells  # misses too
    assert np.array_equal(a.mask, b.mask)
    assert result.workspace_area == full.workspace_area and result.area_error == full.area_error
