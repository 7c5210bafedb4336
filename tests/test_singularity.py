"""Singularity classification, distances and loci."""

import math

import numpy as np

from pkm import Design
from pkm.reproduction.singularity import classify, distances, loci


def test_classify_kinds():
    d = Design()
    assert classify(d, math.pi / 4, math.pi / 4).kind == "none"
    info = classify(d, 0.3, -0.3)
    assert info.kind == "parallel" and info.distances["parallel"] < 1e-12
    info = classify(d, 0.5, d.gamma1 - math.pi / 2)
    assert info.kind == "serial" and info.legs == ("AC",)
    info = classify(d, d.gamma1 + math.pi / 2, 0.5)
    assert info.kind == "serial" and info.legs == ("BC",)


def test_distances_match_closed_form_determinants():
    from pkm.paper.closed_form import A_op, B_op

    g = np.random.default_rng(5).uniform(0.1, 1.2, (30, 3))
    dist = distances(g[:, 0], g[:, 1], g[:, 2])
    np.testing.assert_allclose(dist["parallel"], np.abs(np.linalg.det(A_op(g[:, 1], g[:, 2]))), atol=1e-14)
    B = B_op(g[:, 0], g[:, 1], g[:, 2])
    np.testing.assert_allclose(dist["serial_AC"] * dist["serial_BC"], np.abs(np.linalg.det(B[:, :, :2])), atol=1e-14)


def test_parallel_locus_is_where_AB_is_2L_or_0():
    """sin(g2 + g3) = r4 x r5 vanishes when the links are aligned (|AB| = 2L) or coincide (A = B)."""
    lo = loci(Design(), 201)
    X, Y = np.meshgrid(lo["x"], lo["y"])
    f = lo["signed_parallel"]
    # sign changes between neighbours along x mark the locus; check |AB| ~ 2L there
    from pkm.paper.analytic import inverse_rho
    from pkm.paper.frames import slider_axes_world

    r1, r2, _ = slider_axes_world(Design())
    s = np.sign(f)
    cross = (s[:, 1:] * s[:, :-1] < 0) & np.isfinite(f[:, 1:]) & np.isfinite(f[:, :-1])
    iy, ix = np.nonzero(cross)
    assert iy.size > 10
    P = np.stack([(X[iy, ix] + X[iy, ix + 1]) / 2, Y[iy, ix]], -1)
    rho = inverse_rho(Design(), P, strict=False)
    AB = np.linalg.norm(rho[:, 1:2] * r2 - rho[:, 0:1] * r1, axis=1)
    # away from the edge of reach (serial loci), where the fields change fast between grid points
    far = (np.abs(lo["serial_AC"][iy, ix]) > 0.3) & (np.abs(lo["serial_BC"][iy, ix]) > 0.3)
    ok = np.isfinite(AB) & far
    assert ok.sum() > 10
    assert np.all(np.minimum(np.abs(AB[ok] - 2.0), AB[ok]) < 0.05)
    assert np.any(np.abs(AB[ok] - 2.0) < 0.05)
