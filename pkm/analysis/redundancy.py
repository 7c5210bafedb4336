"""Redundancy resolution of the assisted PKM (eq. 7 of the paper).

3 actuators, 2 task coordinates: ``rho_dot = J^+ t + (I - J^+ J) z`` with J =
J_op (2x3), J^+ its Moore-Penrose pseudo-inverse, t the velocity of C relative
to the table (m/s, table frame) and z any joint-rate vector (m/s) whose
null-space projection is added. Helpers build common choices of z.
"""

from __future__ import annotations

import numpy as np

from pkm.errors import PkmError, SingularityError

__all__ = [
    "hold_table_z",
    "kappa_gradient_z",
    "least_norm_rates",
    "null_space_projector",
    "resolve_rates",
]


def _check_J(J) -> np.ndarray:
    J = np.asarray(J, float)
    if J.ndim != 2 or J.shape[0] >= J.shape[1] or not np.all(np.isfinite(J)):
        raise PkmError(f"J must be a finite m x n matrix with m < n, got shape {J.shape}")
    s = np.linalg.svd(J, compute_uv=False)
    if s[-1] <= 1e-12 * s[0]:
        raise SingularityError("serial", "J has lost rank: no rates realise every task velocity")
    return J


def _check_vec(v, n: int, name: str) -> np.ndarray:
    v = np.asarray(v, float).reshape(-1)
    if v.size != n or not np.all(np.isfinite(v)):
        raise PkmError(f"{name} must be {n} finite numbers, got {v}")
    return v


def null_space_projector(J) -> np.ndarray:
    """``I - J^+ J`` (n x n): projects joint rates onto the null space of J."""
    J = _check_J(J)
    return np.eye(J.shape[1]) - np.linalg.pinv(J) @ J


def least_norm_rates(J, t) -> np.ndarray:
    """``J^+ t``: the joint rates of least Euclidean norm realising task velocity t."""
    J = _check_J(J)
    return np.linalg.pinv(J) @ _check_vec(t, J.shape[0], "t")


def resolve_rates(J, t, z=None) -> np.ndarray:
    """Eq. (7): ``J^+ t + (I - J^+ J) z`` (z = 0 by default). Units of t and z: m/s."""
    J = _check_J(J)
    t = _check_vec(t, J.shape[0], "t")
    Jp = np.linalg.pinv(J)
    out = Jp @ t
    if z is not None:
        z = _check_vec(z, J.shape[1], "z")
        out = out + (np.eye(J.shape[1]) - Jp @ J) @ z
    return out


def hold_table_z(J, t, table_index: int = 2) -> np.ndarray:
    """z that makes the table rate zero (the PKM does all the work), when possible.

    With the one-dimensional null space spanned by n, the result
    ``J^+ t + alpha n`` has component ``table_index`` zero for
    ``alpha = -(J^+ t)_k / n_k``. Returns ``alpha n`` (its own projection).

    Raises:
        SingularityError: the null space has no table component (n_k = 0: the
            PKM alone cannot realise t, e.g. at its serial singularity).
    """
    J = _check_J(J)
    t = _check_vec(t, J.shape[0], "t")
    P = np.eye(J.shape[1]) - np.linalg.pinv(J) @ J
    _, _, vt = np.linalg.svd(J)
    n = vt[-1]
    k = table_index
    if abs(n[k]) < 1e-12:
        raise SingularityError("serial", "the table cannot be held still: the PKM alone cannot realise t")
    alpha = -(np.linalg.pinv(J) @ t)[k] / n[k]
    return P @ (alpha * n)


def kappa_gradient_z(kappa_of_rho, rho, step: float = 1e-6, gain: float = 1.0) -> np.ndarray:
    """z = -gain * grad kappa(rho) (central differences): null-space motion toward lower kappa.

    Args:
        kappa_of_rho: Callable rho (m) -> kappa_op.
        rho: Current joint values, m.
        step: Finite-difference step, m.
        gain: Scale of z, (m/s) per unit gradient.
    """
    rho = np.asarray(rho, float)
    g = np.zeros_like(rho)
    for i in range(rho.size):
        e = np.zeros_like(rho)
        e[i] = step
        g[i] = (kappa_of_rho(rho + e) - kappa_of_rho(rho - e)) / (2 * step)
    return -gain * g
