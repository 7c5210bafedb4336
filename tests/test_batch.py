"""Batch paths: analytic vectorized kinematics and the generic batch Jacobian, against the per-point generic path."""

import math

import numpy as np
import pytest

import pkm
from pkm import Design, PkmError, SingularityError, UnreachableError
from pkm.paper.batch import (
    evaluate_points,
    forward_points,
    generic_jacobians,
    inverse_points,
    kappa_2rows,
    kappa_map,
    kappa_points,
)

from .conftest import sample_working_configurations

rng = np.random.default_rng(7)


@pytest.fixture(scope="module")
def samples():
    d = Design()
    robot = pkm.load("assisted_pkm")
    rhos = np.array(sample_working_configurations(d, 1000, rng, margin=0.02))
    Q = np.array([robot.forward(r) for r in rhos])
    return d, robot, rhos, Q


def test_batch_agrees_with_generic_at_1000_points(samples):
    d, robot, rhos, Q = samples
    Jg = np.array([robot.jacobian(q) for q in Q])
    # analytic batch from slider values
    fp = forward_points(d, rhos)
    assert fp["valid"].all()
    assert np.abs(fp["J_op"] - Jg).max() <= 1e-9
    kg = np.array([pkm.kappa(J) for J in Jg])
    kog = np.array([pkm.kappa(J[:, :2]) for J in Jg])
    np.testing.assert_allclose(fp["kappa_op"], kg, rtol=1e-9)
    np.testing.assert_allclose(fp["kappa_o"], kog, rtol=1e-9)
    # fast kernel from tool positions on the table
    ip = inverse_points(d, fp["c_table"], rhos[:, 2])
    assert ip["inside"].all()
    np.testing.assert_allclose(ip["rho"], rhos, atol=1e-9)
    np.testing.assert_allclose(ip["kappa_op"], kg, rtol=1e-9)
    np.testing.assert_allclose(ip["kappa_o"], kog, rtol=1e-9)
    # generic batch path
    assert np.abs(generic_jacobians(robot, Q) - Jg).max() <= 1e-12


@pytest.mark.parametrize(
    "reference, rows", [("world", "full"), ("table", "full"), ("link_BC", "xyz"), ("table", "xyz")]
)
def test_generic_batch_other_references(samples, reference, rows):
    d, robot, rhos, Q = samples
    Jb = generic_jacobians(robot, Q[:40], reference=reference, rows=rows)
    for k in range(40):
        np.testing.assert_allclose(Jb[k], robot.jacobian(Q[k], reference=reference, rows=rows), atol=1e-12)


def test_generic_batch_errors_name_the_configuration(samples):
    d, robot, rhos, Q = samples
    Qb = Q[:5].copy()
    Qb[3, 1] += 0.1
    with pytest.raises(UnreachableError, match="configuration 3"):
        generic_jacobians(robot, Qb)
    Qn = Q[:5].copy()
    Qn[2, 0] = np.nan
    with pytest.raises(PkmError, match="configuration 2"):
        generic_jacobians(robot, Qn)
    with pytest.raises(PkmError, match="shape"):
        generic_jacobians(robot, Q[:, :3])


def test_generic_batch_parallel_singularity(samples):
    d, robot, rhos, Q = samples
    from pkm.paper.frames import slider_axes_world
    from pkm.paper.seed import _signed_angle

    r1, r2, _ = slider_axes_world(d)
    rho1, rho2 = 1.2, math.sqrt(4 - 1.44)
    C = (rho1 * r1 + rho2 * r2) / 2
    q = np.array([rho1, _signed_angle(-r1, C - rho1 * r1), rho2, _signed_angle(-r2, C - rho2 * r2), 0.0])
    with pytest.raises(SingularityError, match="configuration 1"):
        generic_jacobians(robot, np.stack([Q[0], q]))


def test_kappa_map_equals_evaluate_points_and_masks():
    m = kappa_map(301)
    ev = evaluate_points(m.design, np.stack(np.meshgrid(m.x, m.y), -1))
    assert (ev["inside"] == m.inside).all()
    np.testing.assert_allclose(m.kappa_op[m.inside], ev["kappa_op"][m.inside], rtol=1e-9)
    np.testing.assert_allclose(m.kappa_o[m.inside], ev["kappa_o"][m.inside], rtol=1e-9)
    assert np.isnan(m.kappa_op[~m.inside]).all()
    assert not np.isnan(m.kappa_op[m.inside]).any()
    assert m.x.shape == (301,) and m.kappa_op.shape == (301, 301)


def test_kappa_map_other_design_and_bad_resolution():
    m = kappa_map(101, gamma1_deg=60, theta1_deg=10, length=1.2, limits=((0, 1), (0, 1), (-1, 1)))
    assert m.design.gamma1_deg == pytest.approx(60) and m.inside.any()
    with pytest.raises(PkmError):
        kappa_map(1)


def test_singular_points_are_inf_not_nan():
    # J with rank loss: kappa inf
    J = np.array([[[1.0, 2.0, 0.0], [2.0, 4.0, 0.0]], [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    k = kappa_2rows(J)
    assert k[0] == math.inf and k[1] == pytest.approx(1.0)
    # a serial singular point (AC perpendicular to slider 1) in a widened design: kappa_o inf or huge, kappa_op finite
    d = Design(rho_limits=((0, 1.5), (-1.5, 1.5), (-1, 1)))
    # A = (-0.5, 0), C - A = (0, 1) is perpendicular to r1 = (-1, 0): the locus is the edge of
    # reach (discriminant 0), so sample just inside it
    C = np.array([[-0.5, 1.0 - 1e-12]])
    ev = kappa_points(d, C)
    assert ev["inside"][0]
    assert ev["kappa_o"][0] > 1e5
    # kappa_op vs the generic method (Pinocchio's constraint Jacobians) at the test's own joint values:
    # slider A at (-rho1, 0) = (-0.5, 0), B at (0, -rho2) with |C - B| = L = 1: rho2 = sqrt(0.75) - 1
    import pkm

    robot = pkm.load_design(d)
    J = robot.jacobian(robot.forward([0.5, math.sqrt(0.75) - 1.0, 0.0]))
    assert ev["kappa_op"][0] == pytest.approx(pkm.kappa(J), rel=1e-5)


def test_forward_points_masks_unreachable():
    fp = forward_points(Design(), np.array([[1.5, 1.5, 0.0], [1.0, 1.0, 0.0]]))
    assert fp["valid"].tolist() == [False, True]
    assert np.isnan(fp["J_op"][0]).all() and np.isfinite(fp["J_op"][1]).all()


def _kappa_grid_reference(design, x, y):
    """The kappa map by the test's own closed form over the whole grid (the formula of
    the implementation before issue 20, with whole-grid arrays): working-mode slider
    positions, the assembly-mode mask, J_op in the world, kappa = lambda_max / sqrt(det K)."""
    from pkm.paper.frames import slider_axes_world

    r1, r2, r3 = slider_axes_world(design)
    L = design.length
    cx, cy = np.meshgrid(x, y)
    ok = np.ones(cx.shape, bool)
    rho = []
    for r, (lo, hi) in zip((r1, r2), design.rho_limits[:2], strict=True):
        cr = cx * r[0] + cy * r[1]
        disc = L * L - (cx * cx + cy * cy) + cr * cr
        p = cr + np.sqrt(np.maximum(disc, 0.0))
        ok &= (disc >= 0) & (p >= lo) & (p <= hi)
        rho.append(p)
    r4 = np.stack([cx - rho[0] * r1[0], cy - rho[0] * r1[1]]) / L
    r5 = np.stack([cx - rho[1] * r2[0], cy - rho[1] * r2[1]]) / L
    s = r4[0] * r5[1] - r4[1] * r5[0]
    ok &= s > 0
    s = np.where(ok, s, 1.0)
    ca = -(r1[0] * r4[0] + r1[1] * r4[1]) / s
    cb = -(r2[0] * r5[0] + r2[1] * r5[1]) / s
    J = np.zeros(cx.shape + (2, 3))
    J[..., 0, 0], J[..., 1, 0] = -r5[1] * ca, r5[0] * ca
    J[..., 0, 1], J[..., 1, 1] = r4[1] * cb, -r4[0] * cb
    J[..., 0, 2], J[..., 1, 2] = -r3[0], -r3[1]

    def kappa(M):
        K = M @ np.swapaxes(M, -1, -2)
        k11, k22, k12 = K[..., 0, 0], K[..., 1, 1], K[..., 0, 1]
        a, b = M[..., 0, :], M[..., 1, :]
        n = M.shape[-1]  # det K by Cauchy-Binet: the sum of the squared 2 x 2 minors
        det = sum((a[..., i] * b[..., j] - a[..., j] * b[..., i]) ** 2 for i in range(n) for j in range(i + 1, n))
        lam = 0.5 * (k11 + k22 + np.sqrt((k11 - k22) ** 2 + 4 * k12 * k12))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(det > 0, lam / np.sqrt(np.abs(det)), np.inf)

    return ok, kappa(J[..., :2]), kappa(J)


def test_kappa_map_equals_an_independent_closed_form_and_the_svd():
    """Mask and values of kappa_map against the test's own whole-grid closed form (to
    1e-12) and against SVD condition numbers (to 1e-9), at two designs."""
    for m in (kappa_map(301), kappa_map(157, gamma1_deg=60, theta1_deg=10, length=1.2)):
        ok, ko, kop = _kappa_grid_reference(m.design, m.x, m.y)
        np.testing.assert_array_equal(m.inside, ok)
        assert ok.sum() > 1000
        np.testing.assert_allclose(m.kappa_o[ok], ko[ok], rtol=1e-12)
        np.testing.assert_allclose(m.kappa_op[ok], kop[ok], rtol=1e-12)
        assert np.isnan(m.kappa_o[~ok]).all() and np.isnan(m.kappa_op[~ok]).all()
        ev = evaluate_points(m.design, np.stack(np.meshgrid(m.x, m.y), -1))
        J = ev["J_op"][ok]
        np.testing.assert_allclose(m.kappa_op[ok], np.linalg.cond(J), rtol=1e-9)
        np.testing.assert_allclose(m.kappa_o[ok], np.linalg.cond(J[:, :, :2]), rtol=1e-9)


def _previous_kappa_map(design, n):
    """kappa_map as it was before the candidate columns (commit 29dc35f): the whole grid in
    chunks of 2^14 points, the inside test over every point (same formulas)."""
    from pkm.paper.analytic import working_mode_rho
    from pkm.paper.batch import _kappa_values, bounding_box
    from pkm.paper.frames import slider_axes_world

    xmin, xmax, ymin, ymax = bounding_box(design)
    x, y = np.linspace(xmin, xmax, n), np.linspace(ymin, ymax, n)
    inside = np.empty((n, n), bool)
    ko, kop = np.full((n, n), np.nan), np.full((n, n), np.nan)
    r1, r2, _ = slider_axes_world(design)
    rows = max(1, (1 << 14) // n)
    for a in range(0, n, rows):
        b = min(a + rows, n)
        yy = y[a:b, None]
        cc = x * x + yy * yy
        ok = inside[a:b]
        ok[...] = True
        rhos = []
        for r, (lo, hi) in zip((r1, r2), design.rho_limits[:2], strict=True):
            rho, reach = working_mode_rho(design.length, cc, x * r[0] + yy * r[1])
            ok &= reach & (rho >= lo) & (rho <= hi)
            rhos.append(rho)
        idx = np.flatnonzero(ok)
        if not idx.size:
            continue
        i, j = np.divmod(idx, n)
        mode, kap_o, kap_op = _kappa_values(design, x[j], y[a + i], rhos[0].ravel()[idx], rhos[1].ravel()[idx])
        ok.reshape(-1)[idx[~mode]] = False
        ko[a:b].reshape(-1)[idx[mode]] = kap_o
        kop[a:b].reshape(-1)[idx[mode]] = kap_op
    return x, y, inside, ko, kop


_MAP_DESIGNS = [
    Design(),
    Design.from_degrees(60, 10, 1.2),
    Design.from_degrees(30, 80, 0.7, rho_limits=((-0.3, 1.5), (0.1, 0.9), (-1, 1))),
    Design.from_degrees(45, 0, 1.0),
    Design.from_degrees(20, 135, 2.0, rho_limits=((0.5, 0.6), (-2, 2), (-1, 1))),  # < 1 % of the grid inside
]


@pytest.mark.parametrize("design", _MAP_DESIGNS)
def test_kappa_map_equals_the_previous_implementation(design):
    """Same grid, same mask, same kappas (to 1e-12, inf at the same points) as the whole-grid
    implementation before the candidate columns, at even and odd resolutions."""
    for n in (2, 3, 7, 64, 101, 257, 400):
        m = kappa_map(n, design=design)
        x, y, ok, ko, kop = _previous_kappa_map(design, n)
        assert np.array_equal(m.x, x) and np.array_equal(m.y, y)
        np.testing.assert_array_equal(m.inside, ok)
        for got, ref in ((m.kappa_o, ko), (m.kappa_op, kop)):
            assert np.array_equal(np.isinf(got), np.isinf(ref))
            fin = ok & np.isfinite(ref)
            np.testing.assert_allclose(got[fin], ref[fin], rtol=1e-12, atol=0)
            assert np.isnan(got[~ok]).all() and not np.isnan(got[ok]).any()
        if n >= 64:
            assert 0 < ok.sum() < n * n  # part of the grid outside the workspace


def test_candidate_columns_hold_every_point_near_the_slider_segments():
    """Every point within L of both slider segments (brute force over a random cloud) lies in
    its row's candidate columns, and a zero coefficient of a linear bound is handled."""
    from pkm.paper.batch import _interval_of_linear, _stadium_rows
    from pkm.paper.frames import slider_axes_world

    lo, hi = _interval_of_linear(0.0, np.array([0.5, 2.0]), 0.0, 1.0)
    assert lo.tolist() == [-np.inf, np.inf] and hi.tolist() == [np.inf, -np.inf]
    g = np.random.default_rng(3)
    for d in _MAP_DESIGNS:
        for r, (a, b) in zip(slider_axes_world(d)[:2], d.rho_limits[:2], strict=True):
            P = g.uniform(-3, 3, (20000, 2))
            t = np.clip(P @ r, a, b)
            near = np.linalg.norm(P - t[:, None] * r, axis=1) <= d.length
            xl, xh = _stadium_rows(r, a, b, d.length, P[:, 1])
            x = P[:, 0]
            assert near.any() and (~near).any()
            assert ((x >= xl - 1e-12) & (x <= xh + 1e-12))[near].all()
            # tight: points far outside the stadium are outside the interval
            far = np.linalg.norm(P - t[:, None] * r, axis=1) >= d.length + 1e-6
            assert not ((x > xl + 1e-9) & (x < xh - 1e-9) & far).any()


def test_working_mode_rho_into_equals_working_mode_rho():
    from pkm.paper.analytic import working_mode_rho, working_mode_rho_into

    g = np.random.default_rng(5)
    cc = g.uniform(0, 4, 1000)
    cr = g.uniform(-2, 2, 1000)
    rho, ok = working_mode_rho(1.3, cc, cr)
    out, work = np.empty(1000), np.empty(1000)
    got = working_mode_rho_into(1.3 * 1.3 - cc, cr, out, work)
    assert got is out and ok.any() and (~ok).any()
    np.testing.assert_array_equal(got[ok], rho[ok])
    assert np.isnan(got[~ok]).all()
