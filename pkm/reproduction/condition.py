"""Condition maps (kappa_o, kappa_op over W_o) and the Orthoglide's isotropic continuum.

For gamma1 = 45 deg the Orthoglide alone is isotropic (kappa_o = 1) wherever
the links are perpendicular (gamma2 + gamma3 = 90 deg): C then lies on a
straight segment through O at -45 deg in x0-y0, i.e. across the table axis
(PAPER.md section 5). :func:`isotropic_continuum` finds it on the map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pkm.paper.batch import KappaMap, kappa_map
from pkm.paper.design import Design

__all__ = ["IsotropicSegment", "condition_map", "isotropic_continuum"]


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


def _golden_min(f, a: float, b: float, iters: int = 80) -> float:
    g = (math.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return 0.5 * (a + b)


def isotropic_continuum(kmap: KappaMap, tol: float = 1e-9, coarse: float = 0.05) -> IsotropicSegment | None:
    """Locate the points where kappa_o = 1 and the line they lie on.

    For every map column (fixed x) whose smallest kappa_o is below 1 + coarse,
    the minimum of kappa_o along y is refined by golden-section search on the
    closed form; the refined points with kappa_o <= 1 + tol form the locus.

    Returns None when fewer than 3 such points exist.
    """
    from pkm.paper.batch import evaluate_points

    d = kmap.design
    k = np.where(kmap.inside, kmap.kappa_o, np.inf)
    dy = float(kmap.y[1] - kmap.y[0])
    pts = []
    for j, x in enumerate(kmap.x):
        i = int(np.argmin(k[:, j]))
        if not k[i, j] <= 1.0 + coarse:
            continue

        def f(y, x=x):
            v = evaluate_points(d, np.array([x, y]))
            return float(v["kappa_o"]) if bool(v["inside"]) else np.inf

        y = _golden_min(f, float(kmap.y[i]) - dy, float(kmap.y[i]) + dy)
        if f(y) <= 1.0 + tol:
            pts.append((float(x), y))
    if len(pts) < 3:
        return None
    P = np.array(pts)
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
