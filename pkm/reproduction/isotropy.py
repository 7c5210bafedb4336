"""Isotropy of the assisted PKM (docs/model.md section 5, eqs. 14-18).

``K = J_op J_op^T`` (eq. 14) is isotropic when ``K = tau I`` (eq. 15), i.e.
``k12 = 0`` and ``k11 = k22``. With gamma2 = gamma3 = gamma, k12 = 0 for every
gamma1 and k11 = k22 reduces to eq. (17), solved for gamma1 by eq. (18).
All angles in rad unless the name ends in ``_deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pkm.errors import DesignError, PkmError, UnreachableError
from pkm.paper.batch import evaluate_points
from pkm.paper.closed_form import J_op
from pkm.paper.design import Design

__all__ = [
    "GAMMA2_MAX",
    "IsotropicPose",
    "K_entries",
    "eq17_residual",
    "find_isotropic_design",
    "gamma1_isotropic",
    "isotropic_gamma",
    "isotropy_residual",
    "min_kappa_configuration",
]

#: Largest gamma2 = gamma3 with a real isotropic design, rad: cos(2 gamma) = sqrt(2) - 1
#: (32.765 deg).
GAMMA2_MAX = 0.5 * math.acos(math.sqrt(2.0) - 1.0)


def K_entries(gamma1, gamma2, gamma3):
    """Entries (k11, k12, k22) of K = J_op J_op^T written out (eq. 16).

    With d = 1/sin(g2 + g3), ca = cos(g1 - g3), cb = cos(g1 - g2):
    k11 = d^2 (cos^2 g2 ca^2 + cos^2 g3 cb^2),
    k12 = d^2 (cos g2 sin g2 ca^2 - cos g3 sin g3 cb^2),
    k22 = d^2 (sin^2 g2 ca^2 + sin^2 g3 cb^2) + 1.
    """
    g1, g2, g3 = (np.asarray(g, float) for g in (gamma1, gamma2, gamma3))
    d2 = 1.0 / np.sin(g2 + g3) ** 2
    ca2, cb2 = np.cos(g1 - g3) ** 2, np.cos(g1 - g2) ** 2
    k11 = d2 * (np.cos(g2) ** 2 * ca2 + np.cos(g3) ** 2 * cb2)
    k12 = d2 * (np.cos(g2) * np.sin(g2) * ca2 - np.cos(g3) * np.sin(g3) * cb2)
    k22 = d2 * (np.sin(g2) ** 2 * ca2 + np.sin(g3) ** 2 * cb2) + 1.0
    return k11, k12, k22


def isotropy_residual(gamma1, gamma2, gamma3) -> np.ndarray:
    """``max(|k12|, |k11 - k22|) / tau`` with tau = (k11 + k22)/2: zero iff K = tau I (eq. 15)."""
    k11, k12, k22 = K_entries(gamma1, gamma2, gamma3)
    tau = 0.5 * (k11 + k22)
    return np.maximum(np.abs(k12), np.abs(k11 - k22)) / tau


def eq17_residual(gamma1, gamma):
    """``2 cos^2(g1 - g) (cos^2 g - sin^2 g) - sin^2(2 g)`` (eq. 17); zero on isotropic designs."""
    g1, g = np.asarray(gamma1, float), np.asarray(gamma, float)
    return 2.0 * np.cos(g1 - g) ** 2 * np.cos(2 * g) - np.sin(2 * g) ** 2


def gamma1_isotropic(gamma):
    """Both branches of eq. (18): ``gamma1 = gamma +- acos(sqrt(tan 2g sin 2g / 2))``.

    Args:
        gamma: gamma2 = gamma3, rad, scalar or array.

    Returns:
        (gamma1_plus, gamma1_minus), rad; nan where gamma is outside
        (0, GAMMA2_MAX] (no real isotropic design).
    """
    g = np.asarray(gamma, float)
    arg = np.tan(2 * g) * np.sin(2 * g) / 2.0
    ok = (g > 0) & (g <= GAMMA2_MAX + 1e-15) & (arg >= 0)
    with np.errstate(invalid="ignore"):
        a = np.arccos(np.sqrt(np.clip(np.where(ok, arg, np.nan), 0.0, 1.0)))
    return g + a, g - a


def _bisect(f, a: float, b: float, tol: float = 1e-15) -> float:
    fa, fb = f(a), f(b)
    if fa == 0:
        return a
    if fb == 0:
        return b
    if fa * fb > 0:
        raise UnreachableError("no root in the bracket")
    for _ in range(200):
        m = 0.5 * (a + b)
        fm = f(m)
        if fm == 0 or (b - a) < tol:
            return m
        if fa * fm < 0:
            b, fb = m, fm
        else:
            a, fa = m, fm
    return 0.5 * (a + b)


def isotropic_gamma(gamma1: float) -> float:
    """gamma2 = gamma3 (rad) of the isotropic configuration of a design with gamma1 (rad).

    The root of eq. (17) on the '+' branch of eq. (18) (gamma1 > gamma), found
    by bisection; 32.3049 deg for the Orthoglide (gamma1 = 45 deg).

    Raises:
        DesignError: no isotropic configuration with gamma2 = gamma3 exists.
    """
    f = lambda g: float(gamma1_isotropic(g)[0] - gamma1)  # noqa: E731
    grid = np.linspace(1e-6, GAMMA2_MAX, 2001)
    vals = gamma1_isotropic(grid)[0] - gamma1
    idx = np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0)
    if idx.size == 0:
        raise DesignError(
            f"gamma1 = {math.degrees(gamma1):.6g} deg has no isotropic configuration with gamma2 = gamma3"
        )
    # the largest root: the one farthest from the parallel singularity gamma -> 0
    i = idx[-1]
    return _bisect(f, float(grid[i]), float(grid[i + 1]))


@dataclass(frozen=True)
class IsotropicPose:
    """A configuration found by a search.

    Attributes:
        design: The design searched.
        rho: (rho1, rho2), m.
        c_world: Point C, world frame, m.
        gamma2, gamma3: Pose angles, rad.
        kappa_op: Condition number of J_op there.
    """

    design: Design
    rho: tuple[float, float]
    c_world: tuple[float, float]
    gamma2: float
    gamma3: float
    kappa_op: float


def min_kappa_configuration(design: Design, resolution: int = 201, rounds: int = 40) -> IsotropicPose:
    """The configuration of minimum kappa_op inside the workspace W_o of a design.

    A grid search over W_o's bounding box (C positions in the working mode,
    within the slider limits) followed by shrinking local grids around the
    best point, until the cell is below 1e-13 m.

    Args:
        design: The design.
        resolution: Points per axis of each grid.
        rounds: Maximum number of refinement rounds.
    """
    from pkm.paper.batch import bounding_box

    xmin, xmax, ymin, ymax = bounding_box(design)
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    hx, hy = 0.5 * (xmax - xmin), 0.5 * (ymax - ymin)
    best = None
    for _ in range(rounds):
        x = np.linspace(cx - hx, cx + hx, resolution)
        y = np.linspace(cy - hy, cy + hy, resolution)
        C = np.stack(np.meshgrid(x, y), -1)
        ev = evaluate_points(design, C)
        k = np.where(ev["inside"], ev["kappa_op"], np.inf)
        i = int(np.argmin(k))
        if not np.isfinite(k.flat[i]):
            if best is None:
                raise UnreachableError("the workspace of this design is empty")
            break
        cx, cy = C.reshape(-1, 2)[i]
        best = (
            float(k.flat[i]),
            (float(cx), float(cy)),
            ev["rho"].reshape(-1, 2)[i],
            float(ev["gamma2"].flat[i]),
            float(ev["gamma3"].flat[i]),
        )
        hx, hy = 4 * hx / (resolution - 1), 4 * hy / (resolution - 1)
        if max(hx, hy) < 1e-13:
            break
    if best is None:  # no round searched
        raise PkmError(f"rounds must be at least 1, got {rounds}")
    kap, c, rho, g2, g3 = best
    return IsotropicPose(design, (float(rho[0]), float(rho[1])), c, g2, g3, kap)


def find_isotropic_design(theta1: float = math.pi / 4, length: float = 1.0) -> tuple[Design, float]:
    """The isotropic design whose actuators all move C at the same speed (case 3).

    Searches the isotropic designs of eq. (18) ('+' branch, gamma2 = gamma3 =
    gamma) for the one where every column of J_op has unit norm, i.e. moving
    any one actuator alone moves C at the actuator's speed; returns that design
    and its gamma (rad). The answer is gamma1 = 60 deg, gamma = 30 deg: slider
    and table axes 120 deg apart.
    """

    def col_norm_gap(g: float) -> float:
        g1 = float(gamma1_isotropic(g)[0])
        J = J_op(g1, g, g)
        return float(np.linalg.norm(J[:, 0]) - np.linalg.norm(J[:, 2]))

    grid = np.linspace(1e-3, GAMMA2_MAX, 400)
    vals = np.array([col_norm_gap(g) for g in grid])
    idx = np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0)
    if idx.size == 0:
        raise DesignError("no isotropic design with equal actuator columns")
    g = _bisect(col_norm_gap, float(grid[idx[0]]), float(grid[idx[0] + 1]))
    g1 = float(gamma1_isotropic(g)[0])
    return Design(g1, theta1, length), g
