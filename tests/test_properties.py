"""Property-based tests (hypothesis) over random designs and working-mode configurations."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import pkm
from pkm.analysis.redundancy import least_norm_rates, null_space_projector, resolve_rates
from pkm.paper.analytic import forward_c, gammas, inverse_rho
from pkm.paper.closed_form import J_op, kappa

SETTINGS = settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
_ROBOTS: dict = {}


def _robot(d):
    if d not in _ROBOTS:
        _ROBOTS[d] = pkm.load_design(d)
    return _ROBOTS[d]


designs = st.builds(
    lambda g, t, L: pkm.Design(math.radians(g), math.radians(t), L, ((0, 1.5 * L), (0, 1.5 * L), (-1, 1))),
    st.floats(20, 70),
    st.floats(-180, 180),
    st.floats(0.5, 2.0),
)


@st.composite
def configurations(draw, margin=0.05):
    d = draw(designs)
    L = d.length
    rho = np.array([draw(st.floats(0, 1.5 * L)), draw(st.floats(0, 1.5 * L)), draw(st.floats(-1, 1))])
    C = forward_c(d, rho[0], rho[1], strict=False)
    assume(np.all(np.isfinite(C)))
    g2, g3 = gammas(d, rho[0], rho[1], C)
    assume(math.sin(g2 + g3) > margin)
    assume(math.cos(d.gamma1 - g3) > margin and math.cos(d.gamma1 - g2) > margin)  # working mode
    return d, rho, C, float(g2), float(g3)


@SETTINGS
@given(configurations())
def test_fk_closes_and_ik_fk_round_trips(cfg):
    d, rho, C, g2, g3 = cfg
    r = _robot(d)
    q = r.forward(rho)
    assert np.linalg.norm(r.constraint_residual(q)) <= 1e-10
    Cq = r.frame_position(q, "tool", "world")[:2]
    np.testing.assert_allclose(Cq, C, atol=1e-10)
    np.testing.assert_allclose(inverse_rho(d, Cq), rho[:2], atol=1e-9 * d.length)
    np.testing.assert_allclose(r.forward(np.append(inverse_rho(d, Cq), rho[2])), q, atol=1e-9)


@SETTINGS
@given(configurations(margin=0.1))
def test_generic_J_op_equals_finite_differences(cfg):
    """Generic J_op vs central finite differences of the closed-loop forward kinematics, at drawn
    configurations (generic vs the closed form: tests/test_jacobian.py, 200 pairs; batch vs generic:
    tests/test_batch.py, 1000 points)."""
    d, rho, C, g2, g3 = cfg
    r = _robot(d)
    q = r.forward(rho)
    J = r.jacobian(q)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        lo, hi = d.rho_limits[k]
        if not (lo <= rho[k] - h and rho[k] + h <= hi):
            continue
        fd = (
            r.frame_position(r.forward(rho + e, seed=q), "tool", "table")
            - r.frame_position(r.forward(rho - e, seed=q), "tool", "table")
        )[:2] / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, atol=1e-6)


@SETTINGS
@given(configurations(), st.lists(st.floats(-1, 1), min_size=5, max_size=5))
def test_pseudo_inverse_identities_and_least_norm(cfg, v):
    d, rho, C, g2, g3 = cfg
    J = J_op(d.gamma1, g2, g3)
    # independent: (J J^T)^-1 of the 2 x 2 written out; the least-norm rates J^T (J J^T)^-1 t and
    # the null-space projector I - J^T (J J^T)^-1 J
    a, b, dd = J[0] @ J[0], J[0] @ J[1], J[1] @ J[1]
    inv = np.array([[dd, -b], [-b, a]]) / (a * dd - b * b)
    N = null_space_projector(J)
    np.testing.assert_allclose(N, np.eye(3) - J.T @ inv @ J, atol=1e-9)
    t, z = np.array(v[:2]), np.array(v[2:])
    np.testing.assert_allclose(least_norm_rates(J, t), J.T @ inv @ t, atol=1e-9)
    r = resolve_rates(J, t, z)
    np.testing.assert_allclose(r, J.T @ inv @ t + (np.eye(3) - J.T @ inv @ J) @ z, atol=1e-9)


@SETTINGS
@given(configurations(), st.floats(-180, 180))
def test_kappa_at_least_one_and_invariant_under_world_rotation(cfg, phi):
    d, rho, C, g2, g3 = cfg
    J = _robot(d).jacobian(_robot(d).forward(rho))
    assert kappa(J) >= 1.0 - 1e-12 and kappa(J[:, :2]) >= 1.0 - 1e-12
    d2 = d.with_(theta1=d.theta1 + math.radians(phi))  # the whole machine rotated in the world
    r2 = _robot(d2)
    J2 = r2.jacobian(r2.forward(rho))
    np.testing.assert_allclose(J2, J, atol=1e-9)
    assert kappa(J2) == pytest.approx(kappa(J), rel=1e-9)
