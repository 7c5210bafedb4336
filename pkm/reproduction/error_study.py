"""Velocity-error study of the paper (docs/model.md section 8, Figs. 10 and 11).

For alpha in [0, 2 pi]: a reference task velocity x_r = v_r (cos a, sin a)
(v_r = 100 m/s), the least-norm joint rates rho_r = J^+ x_r, disturbed joint
rates rho_e = rho_r + rho_p (rho_p = (0.5, 0.5, 0.5) m/s), the resulting task
velocity x_e = J rho_e, the absolute error eps_x = |x_r - x_e| (m/s) and the
ratio of relative errors (|x_r - x_e|/|x_r|) / (|rho_e - rho_r|/|rho_r|).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkm.analysis.redundancy import least_norm_rates
from pkm.errors import PkmError

__all__ = ["ErrorStudy", "RHO_P", "V_R", "error_study"]

V_R = 100.0  #: m/s, the paper's reference speed
RHO_P = (0.5, 0.5, 0.5)  #: m/s, the paper's joint-rate perturbation (norm 0.866)


@dataclass(frozen=True)
class ErrorStudy:
    """Results of :func:`error_study` for one J.

    Attributes:
        alpha: Directions, rad.
        abs_error: eps_x(alpha), m/s.
        ratio: Ratio of relative errors (dimensionless).
    """

    alpha: np.ndarray
    abs_error: np.ndarray
    ratio: np.ndarray


def error_study(J, n_alpha: int = 361, v_r: float = V_R, rho_p=RHO_P) -> ErrorStudy:
    """Run the algorithm of docs/model.md section 8 for a Jacobian J (2 x n).

    Args:
        J: J_op (2x3) or J_o (2x2).
        n_alpha: Samples of alpha over [0, 2 pi] (endpoints included).
        v_r: Reference speed, m/s.
        rho_p: Joint-rate perturbation, m/s (length n).
    """
    J = np.asarray(J, float)
    rho_p = np.asarray(rho_p, float)[: J.shape[1]]
    if J.ndim != 2 or J.shape[0] != 2 or rho_p.size != J.shape[1] or not np.all(np.isfinite(J)):
        raise PkmError(f"J must be a finite 2 x n matrix matching rho_p, got {J.shape}")
    alpha = np.linspace(0.0, 2 * np.pi, n_alpha)
    abs_err = np.empty(n_alpha)
    ratio = np.empty(n_alpha)
    for i, a in enumerate(alpha):  # the paper's loop, literally
        x_r = v_r * np.array([np.cos(a), np.sin(a)])
        rho_r = least_norm_rates(J, x_r)
        rho_e = rho_r + rho_p
        x_e = J @ rho_e
        eps = np.linalg.norm(x_r - x_e)
        abs_err[i] = eps
        ratio[i] = (eps / np.linalg.norm(x_r)) / (np.linalg.norm(rho_e - rho_r) / np.linalg.norm(rho_r))
    return ErrorStudy(alpha, abs_err, ratio)
