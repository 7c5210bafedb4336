"""Vectorized (numpy) kinematics of the paper's machine for N points at once.

Analytic inverse kinematics, pose angles, J_op, J_o and kappa over arrays;
singular points give kappa = inf, points outside the workspace are masked
(``inside`` False, values nan), never an unmasked nan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .analytic import gammas
from .closed_form import J_op
from .design import Design
from .frames import slider_axes_world

__all__ = ["KappaMap", "kappa_2rows", "kappa_map", "evaluate_points"]


def kappa_2rows(J: np.ndarray) -> np.ndarray:
    """Condition number of stacked 2 x n matrices, closed form (no SVD).

    kappa = lambda_max / sqrt(det K) with K = J J^T, lambda_max its largest
    eigenvalue and det K by Cauchy-Binet (sum of squared 2x2 minors), which
    stays accurate near rank loss. ``inf`` where det K = 0.
    """
    J = np.asarray(J, float)
    a, b = J[..., 0, :], J[..., 1, :]
    k11 = np.einsum("...i,...i->...", a, a)
    k22 = np.einsum("...i,...i->...", b, b)
    k12 = np.einsum("...i,...i->...", a, b)
    n = J.shape[-1]
    det = np.zeros(J.shape[:-2])
    for i in range(n):
        for j in range(i + 1, n):
            m = a[..., i] * b[..., j] - a[..., j] * b[..., i]
            det = det + m * m
    lam = 0.5 * (k11 + k22 + np.sqrt((k11 - k22) ** 2 + 4.0 * k12 * k12))
    with np.errstate(divide="ignore", invalid="ignore"):
        k = lam / np.sqrt(det)
    return np.where(det > 0, k, np.inf)


@dataclass(frozen=True)
class KappaMap:
    """kappa_o and kappa_op sampled over the workspace's bounding box.

    Attributes:
        x, y: Grid coordinates of C in the world frame (m), 1-D arrays.
        inside: Mask (len(y), len(x)): C reachable in the working mode within
            the slider limits.
        rho: Slider positions (len(y), len(x), 2), m (nan outside).
        gamma2, gamma3: Pose angles (rad, nan outside).
        kappa_o, kappa_op: Condition numbers (nan outside, inf at singularities).
        design: The design mapped.
    """

    x: np.ndarray
    y: np.ndarray
    inside: np.ndarray
    rho: np.ndarray
    gamma2: np.ndarray
    gamma3: np.ndarray
    kappa_o: np.ndarray
    kappa_op: np.ndarray
    design: Design

    @property
    def cell_area(self) -> float:
        """Area of one grid cell, m^2."""
        return float((self.x[1] - self.x[0]) * (self.y[1] - self.y[0]))


def evaluate_points(design: Design, c_world: np.ndarray) -> dict:
    """IK, working-mode mask, pose angles, J_op and kappa for points C (..., 2), world, m.

    Returns:
        dict with ``inside`` (bool mask), ``rho`` (..., 2), ``gamma2``, ``gamma3``,
        ``J_op`` (..., 2, 3), ``kappa_o``, ``kappa_op`` (nan where not inside).
    """
    r1, r2, _ = slider_axes_world(design)
    C = np.asarray(c_world, float)
    L = design.length
    cc = np.einsum("...i,...i->...", C, C)
    rhos, ok = [], np.ones(C.shape[:-1], bool)
    for r, (lo, hi) in zip((r1, r2), design.rho_limits[:2]):
        cr = C @ r
        disc = L * L - cc + cr * cr
        ok &= disc >= 0
        rho = cr + np.sqrt(np.maximum(disc, 0.0))
        ok &= (rho >= lo) & (rho <= hi)
        rhos.append(rho)
    rho = np.stack(rhos, -1)
    g2, g3 = gammas(design, rho[..., 0], rho[..., 1], C)
    ok &= np.sin(g2 + g3) > 0  # assembly mode of PAPER.md section 2
    J = J_op(design.gamma1, g2, g3)
    Jm = np.where(ok[..., None, None], J, 0.0)
    k_op = np.where(ok, kappa_2rows(Jm), np.nan)
    k_o = np.where(ok, kappa_2rows(Jm[..., :2]), np.nan)
    nan = np.where(ok, 0.0, np.nan)
    return {
        "inside": ok,
        "rho": rho + nan[..., None],
        "gamma2": g2 + nan,
        "gamma3": g3 + nan,
        "J_op": J + nan[..., None, None],
        "kappa_o": k_o,
        "kappa_op": k_op,
    }


def bounding_box(design: Design) -> tuple[float, float, float, float]:
    """World bounding box (xmin, xmax, ymin, ymax) in m containing W_o."""
    r1, r2, _ = slider_axes_world(design)
    pts = [lim * r for r, lims in zip((r1, r2), design.rho_limits[:2]) for lim in lims]
    pts = np.array(pts)
    L = design.length
    return (pts[:, 0].min() - L, pts[:, 0].max() + L, pts[:, 1].min() - L, pts[:, 1].max() + L)


def kappa_map(resolution: int = 1000, gamma1_deg: float = 45.0, theta1_deg: float = 45.0,
              length: float = 1.0, limits=None, design: Design | None = None) -> KappaMap:
    """kappa_o and kappa_op over resolution x resolution points of W_o's bounding box.

    Args:
        resolution: Points per axis.
        gamma1_deg, theta1_deg: Design angles, deg.
        length: Link length L, m.
        limits: rho limits ((lo, hi),) * 3 in m; default the paper's.
        design: A :class:`Design` instead of the four parameters above.
    """
    if design is None:
        kw = {} if limits is None else {"rho_limits": tuple(limits)}
        design = Design.from_degrees(gamma1_deg, theta1_deg, length, **kw)
    xmin, xmax, ymin, ymax = bounding_box(design)
    x = np.linspace(xmin, xmax, int(resolution))
    y = np.linspace(ymin, ymax, int(resolution))
    C = np.stack(np.meshgrid(x, y), -1)
    ev = evaluate_points(design, C)
    return KappaMap(x, y, ev["inside"], ev["rho"], ev["gamma2"], ev["gamma3"], ev["kappa_o"], ev["kappa_op"], design)
