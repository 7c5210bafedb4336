"""Condition maps (kappa_o, kappa_op over W_o) and the Orthoglide's isotropic continuum.

For gamma1 = 45 deg the Orthoglide alone is isotropic (kappa_o = 1) wherever
the links are perpendicular (gamma2 + gamma3 = 90 deg): C then lies on a
straight segment through O at -45 deg in x0-y0, i.e. across the table axis
(docs/model.md section 5). :func:`isotropic_continuum` finds it on the map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pkm.paper.batch import KappaMap, kappa_map
from pkm.paper.design import Design

__all__ = ["IsotropicSegment", "condition_map", "golden_min_columns", "isotropic_continuum"]


def condition_map(design: Design, resolution: int = 400) -> KappaMap:
    """kappa_o and kappa_op over W_o's bounding box (see :func:`pkm.paper.batch.kappa_map`)."""
    return kappa_map(resolution, design=design)


@dataclass(frozen=True)
class IsotropicSegment:
    """The locus kappa_o = 1 found on a map.

    Attributes:
        points: Points (k, 2) with kappa_o <= 1 + tol, world frame, m.
        angle_deg: Direction of the least-squares line through them, deg from x0
            in (-90, 90].
        endpoints: The two extreme points along that line, m.
        length: Distance between the endpoints, m.
        max_offset: Largest distance of a point from the line, m (straightness).
    """

    points: np.ndarray
    angle_deg: float
    endpoints: np.ndarray
    length: float
    max_offset: float


_GOLDEN = (math.sqrt(5) - 1) / 2


def golden_min_columns(f, a: np.ndarray, b: np.ndarray, iters: int = 80) -> np.ndarray:
    """Golden-section minimisation of ``f`` on many brackets at once.

    Every element runs the classic scalar golden-section search on its own
    bracket ``[a[k], b[k]]``; the steps are the same as the scalar algorithm's,
    element by element (each iteration shrinks the bracket by 0.618).

    Args:
        f: Vectorised objective: an array of abscissae (n,) to values (n,)
            (``inf`` allowed, e.g. outside the domain).
        a: Lower ends of the brackets, shape (n,).
        b: Upper ends of the brackets, shape (n,).
        iters: Number of shrinking steps.

    Returns:
        Midpoints of the final brackets, shape (n,).
    """
    a, b = np.array(a, float), np.array(b, float)
    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        left = fc < fd  # the minimum is in [a, d]: drop (d, b]; otherwise drop [a, c)
        a, b = np.where(left, a, c), np.where(left, d, b)
        probe = np.where(left, b - _GOLDEN * (b - a), a + _GOLDEN * (b - a))
        fp = f(probe)
        c, d, fc, fd = (
            np.where(left, probe, d),
            np.where(left, c, probe),
            np.where(left, fp, fd),
            np.where(left, fc, fp),
        )
    return 0.5 * (a + b)


def isotropic_continuum(kmap: KappaMap, tol: float = 1e-9, coarse: float = 0.05) -> IsotropicSegment | None:
    """Locate the points where kappa_o = 1 and the line they lie on.

    For every map column (fixed x) whose smallest kappa_o is below 1 + coarse,
    the minimum of kappa_o along y is refined by golden-section search on the
    closed form (all such columns at once, :func:`golden_min_columns`, within
    one grid step of the map's minimum); the refined points with
    kappa_o <= 1 + tol form the locus.

    Returns None when fewer than 3 such points exist.
    """
    from pkm.paper.batch import evaluate_points

    d = kmap.design
    k = np.where(kmap.inside, kmap.kappa_o, np.inf)
    dy = float(kmap.y[1] - kmap.y[0])
    i = np.argmin(k, axis=0)
    cols = np.nonzero(k[i, np.arange(k.shape[1])] <= 1.0 + coarse)[0]
    x = np.asarray(kmap.x, float)[cols]

    def f(y):
        v = evaluate_points(d, np.stack([x, y], -1))
        return np.where(v["inside"], v["kappa_o"], np.inf)

    if cols.size < 3:
        return None
    y0 = np.asarray(kmap.y, float)[i[cols]]
    y = golden_min_columns(f, y0 - dy, y0 + dy)
    keep = f(y) <= 1.0 + tol
    if np.count_nonzero(keep) < 3:
        return None
    P = np.stack([x[keep], y[keep]], -1)
    c = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - c)
    u = vt[0]
    ang = math.degrees(math.atan2(u[1], u[0]))
    if ang <= -90:
        ang += 180
    elif ang > 90:
        ang -= 180
    t = (P - c) @ u
    off = np.abs((P - c) @ vt[1])
    ends = np.array([c + t.min() * u, c + t.max() * u])
    return IsotropicSegment(P, ang, ends, float(t.max() - t.min()), float(off.max()))
