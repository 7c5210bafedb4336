"""pkm.analysis on the bundled five-bar against its analytic model (pkm.describe.fivebar), both assembly modes."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pkm
from pkm.analysis import analyze
from pkm.analysis.conditioning import kappa_of
from pkm.describe.fivebar import FiveBar

FB = FiveBar()
GRID = 60
Q1, Q2 = 2.0, 1.1  # a configuration away from singularities (elbows 1 m apart, l2 = 0.8 m)


def _mode(q1, q2, p):
    e1, e2 = FB.elbows(q1, q2)
    u, v = e2 - e1, p - e1
    return int(np.sign(u[0] * v[1] - u[1] * v[0]))


def _seed(mode):
    p = FB.forward(Q1, Q2, mode)
    a1, a2 = FB.passive_angles(Q1, Q2, p)
    return np.array([Q1, a1, Q2, a2])


@pytest.fixture(scope="module")
def robot():
    return pkm.load("fivebar")


@pytest.fixture(scope="module", params=[+1, -1], ids=["mode+1", "mode-1"])
def case(request, robot):
    return request.param, analyze(robot, "tool", "world", "xy", grid=GRID, seed=_seed(request.param))


def test_the_seed_picks_the_assembly_mode(case):
    mode, a = case
    ok = np.flatnonzero(a.samples.solved)
    modes = np.array([_mode(a.samples.actuated[k, 0], a.samples.actuated[k, 1], a.points[k]) for k in ok])
    assert ok.size > 0.9 * GRID * GRID
    assert _mode(*a.samples.actuated[a.samples.start], a.points[a.samples.start]) == mode
    assert np.mean(modes == mode) >= 0.99


def test_points_and_kappa_equal_the_analytic_model_at_every_sample(case):
    _, a = case
    worst_p = worst_k = worst_near = 0.0
    for k in np.flatnonzero(a.samples.solved):
        q1, q2 = a.samples.actuated[k]
        m = _mode(q1, q2, a.points[k])
        p = FB.forward(q1, q2, m)  # analytic circle intersection in that sample's mode
        worst_p = max(worst_p, float(np.abs(p - a.points[k]).max()))
        k_ref = float(kappa_of(FB.jacobian(q1, q2, p)))
        err = abs(a.kappa[k] - k_ref) / k_ref
        if k_ref <= 1000:
            worst_k = max(worst_k, err)
        else:  # near a singularity the closure residual (~1e-13 m) is amplified by the conditioning
            worst_near = max(worst_near, err)
    assert worst_p < 1e-9
    assert worst_k <= 1e-9
    assert worst_near <= 1e-8


def test_isotropic_point_is_where_the_analytic_formula_has_it(case):
    from scipy.optimize import minimize

    mode, a = case
    b = a.best
    p = FB.forward(b.actuated[0], b.actuated[1], _mode(b.actuated[0], b.actuated[1], a.best_point))
    np.testing.assert_allclose(a.best_point, p, atol=1e-9)
    assert abs(float(kappa_of(FB.jacobian(b.actuated[0], b.actuated[1], p))) - 1.0) < 1e-7
    assert abs(b.kappa - 1.0) < 1e-7

    # independently: minimise the analytic kappa from the best sample; it reaches 1 next to the same point
    def k_analytic(x):
        try:
            pp = FB.forward(x[0], x[1], _mode(*a.samples.actuated[a.best_sample], a.points[a.best_sample]))
        except pkm.UnreachableError:
            return 1e9
        return float(kappa_of(FB.jacobian(x[0], x[1], pp)))

    x0 = a.samples.actuated[a.best_sample]
    r = minimize(k_analytic, x0, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-13})
    assert abs(r.fun - 1.0) < 1e-7
    # the isotropic configurations form a curve; the generic refinement stays within the sample's cell
    assert np.max(np.abs(b.actuated - x0)) <= 2 * max(a.grid.steps)


def test_serial_loci_lie_where_a_proximal_and_distal_link_align(case):
    """Serial singularities of the five-bar: det J = 0 when a distal link is perpendicular to its elbow's
    velocity, (P - E_i) . dE_i/dq_i = 0 (B of the analytic model singular)."""
    _, a = case
    L = a.loci["serial"]
    assert L.shape[0] > 10
    h = max(a.grid.steps)
    for q1, q2 in L:
        e1, e2 = FB.elbows(q1, q2)
        # nearest solved sample's mode gives the tool point
        k = int(np.argmin(np.sum((a.samples.actuated - [q1, q2]) ** 2, axis=1) + np.where(a.samples.solved, 0, 1e9)))
        p = FB.forward(q1, q2, _mode(*a.samples.actuated[k], a.points[k]))
        b = [
            abs((p - e) @ (FB.l1 * np.array([-math.sin(t), math.cos(t)]))) / (FB.l1 * FB.l2)
            for e, t in ((e1, q1), (e2, q2))
        ]
        assert min(b) < 2 * h  # within a cell of the analytic locus (the measure moves ~1 per rad)
