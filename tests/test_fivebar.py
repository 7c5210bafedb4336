"""The five-bar asset: analytic model against the generic closed-loop machinery, both assembly modes."""

import math

import numpy as np
import pytest

import pkm
from pkm import DesignError, UnreachableError
from pkm.describe.fivebar import FiveBar

rng = np.random.default_rng(9)


def cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


@pytest.fixture(scope="module")
def fivebar():
    return pkm.load("fivebar")


def _reachable(fb, n):
    out = []
    while len(out) < n:
        q1, q2 = rng.uniform(0.2, 2.9), rng.uniform(0.2, 2.9)
        try:
            P = fb.forward(q1, q2, +1)
        except UnreachableError:
            continue
        e1, e2 = fb.elbows(q1, q2)
        # away from singularities: distal links not aligned, proximal not along distal
        if (
            abs(cross(P - e1, P - e2)) > 0.05
            and min(abs(cross(e1 - fb.bases()[0], P - e1)), abs(cross(e2 - fb.bases()[1], P - e2))) > 0.05
        ):
            out.append((q1, q2))
    return out


def test_structure(fivebar):
    assert fivebar.actuated == ("q1", "q2") and fivebar.mobility == 2 and getattr(fivebar, "design", None) is None


@pytest.mark.parametrize("mode", [+1, -1])
def test_generic_jacobian_equals_analytic_in_both_modes(fivebar, mode):
    fb = FiveBar()
    worst = 0.0
    for q1, q2 in _reachable(fb, 60):
        P = fb.forward(q1, q2, mode)
        p1, p2 = fb.passive_angles(q1, q2, P)
        seed = np.array([q1, p1 + rng.normal(0, 0.05), q2, p2 + rng.normal(0, 0.05)])
        q = fivebar.forward([q1, q2], seed=seed)
        np.testing.assert_allclose(fivebar.frame_position(q)[:2], P, atol=1e-10)
        try:
            J = fivebar.jacobian(q, reference="world")
        except pkm.SingularityError:
            continue
        worst = max(worst, float(np.abs(J - fb.jacobian(q1, q2, P)).max()))
    assert worst <= 1e-9


def test_modes_differ(fivebar):
    fb = FiveBar()
    q1, q2 = 1.9, 1.2
    Ps = [fb.forward(q1, q2, m) for m in (1, -1)]
    qs = []
    for P in Ps:
        p1, p2 = fb.passive_angles(q1, q2, P)
        qs.append(fivebar.forward([q1, q2], seed=[q1, p1, q2, p2]))
    assert np.linalg.norm(fivebar.frame_position(qs[0]) - fivebar.frame_position(qs[1])) > 0.5


def test_bad_dimensions_and_unreachable():
    with pytest.raises(DesignError):
        FiveBar(d=-1)
    with pytest.raises(UnreachableError):
        FiveBar().forward(math.pi, 0.0)  # elbows 2 l1 + d apart > 2 l2
