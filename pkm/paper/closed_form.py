"""The paper's closed-form velocity model, eqs. (2)-(14) of Moreno & Pamanes (2011).

Everything is expressed in the table frame T of docs/model.md section 2 (y along the
table's motion axis). Angles in rad; the functions broadcast over numpy arrays
of angles, so a whole grid is one call.

Names follow the paper: ``A_op``, ``B_op``, ``J_op`` (assisted PKM, 2x3),
``J_o`` (Orthoglide alone, 2x2), ``gamma1``/``gamma2``/``gamma3``.
"""

from __future__ import annotations

import numpy as np

from pkm.errors import PkmError, SingularityError

#: Largest number of points (broadcast size of the angle arrays) one call accepts;
#: bigger inputs are refused before anything is allocated (use chunks).
MAX_POINTS = 10**7

#: |sin(gamma2 + gamma3)| at or below which J_op does not exist (parallel singularity);
#: the generic path's test (sigma ratio <= 1e-8) is the same distance for this machine.
PARALLEL_TOL = 2e-8

__all__ = [
    "MAX_POINTS",
    "PARALLEL_TOL",
    "A_op",
    "B_op",
    "J_o",
    "J_op",
    "K_matrix",
    "kappa",
    "unit_vectors",
]


def unit_vectors(gamma1, gamma2, gamma3) -> dict:
    """The unit vectors r1..r5 of the paper in table coordinates.

    Args:
        gamma1: Half the angle between the slider axes, rad.
        gamma2: Direction of link BC from the table axis, rad.
        gamma3: Direction of link AC from the table axis, rad.

    Returns:
        ``{"r1": ..., ..., "r5": ...}``, each an array of shape ``(..., 2)``:
        r1, r2 the positive slider directions, r3 the table axis, r4 = (C-A)/L,
        r5 = (C-B)/L.
    """
    g1, g2, g3 = _angles(False, gamma1, gamma2, gamma3)
    s1, c1 = np.sin(g1), np.cos(g1)
    return {
        "r1": np.stack([-s1, -c1], axis=-1),
        "r2": np.stack([s1, -c1], axis=-1),
        "r3": np.stack([np.zeros_like(g1), np.ones_like(g1)], axis=-1),
        "r4": np.stack([np.sin(g3), np.cos(g3)], axis=-1),
        "r5": np.stack([-np.sin(g2), np.cos(g2)], axis=-1),
    }


def A_op(gamma2, gamma3, strict: bool = True) -> np.ndarray:
    """Parallel Jacobian A_op (eq. 11), rows (AC, BC): ``[[sin g3, cos g3], [-sin g2, cos g2]]``.

    The paper lists the rows in the order (BC, AC); J_op does not depend on it.
    Shape ``(..., 2, 2)``. Non-finite angles raise PkmError (``strict``).
    """
    g2, g3 = _angles(strict, gamma2, gamma3)
    return np.stack([np.stack([np.sin(g3), np.cos(g3)], -1), np.stack([-np.sin(g2), np.cos(g2)], -1)], -2)


def B_op(gamma1, gamma2, gamma3, strict: bool = True) -> np.ndarray:
    """Serial Jacobian B_op (eq. 12), rows (AC, BC), columns (rho1, rho2, rho3).

    ``[[-cos(g1-g3), 0, -cos g3], [0, -cos(g1-g2), -cos g2]]``; shape ``(..., 2, 3)``.
    Non-finite angles raise PkmError (``strict``).
    """
    g1, g2, g3 = _angles(strict, gamma1, gamma2, gamma3)
    z = np.zeros_like(g1)
    return np.stack(
        [
            np.stack([-np.cos(g1 - g3), z, -np.cos(g3)], -1),
            np.stack([z, -np.cos(g1 - g2), -np.cos(g2)], -1),
        ],
        -2,
    )


def _real_array(x, what: str) -> np.ndarray:
    """``x`` as a float array; PkmError for str, None, complex, object or ragged input."""
    if x is None or isinstance(x, (str, bytes)):
        raise PkmError(f"{what} must be real numbers, got {type(x).__name__}")
    if isinstance(x, int) and not isinstance(x, bool) and abs(x) > 2**1023:
        raise PkmError(f"{what} must be real numbers of float range, got an integer of {len(str(abs(x)))} digits")
    try:
        a = np.asarray(x)
    except (TypeError, ValueError, OverflowError):
        raise PkmError(f"{what} must be a number or a regular array of numbers") from None
    if a.dtype.kind not in "iuf":
        raise PkmError(f"{what} must be real numbers, got an array of dtype {a.dtype}")
    return a.astype(float, copy=False)


def _angles(strict: bool, *gs):
    arrs = [_real_array(g, "angles (rad)") for g in gs]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrs))
    except ValueError:
        raise PkmError(f"angle arrays of shapes {', '.join(str(a.shape) for a in arrs)} do not broadcast") from None
    if int(np.prod(shape, dtype=float)) > MAX_POINTS:
        raise PkmError(f"{int(np.prod(shape, dtype=float))} points in one call exceed MAX_POINTS = {MAX_POINTS}")
    out = np.broadcast_arrays(*arrs)
    if strict:
        bad = [i + 1 for i, a in enumerate(out) if not np.isfinite(a).all()]
        if bad:
            raise PkmError(f"angles must be finite (rad): argument(s) {bad} hold nan or inf")
    return out


def J_op(gamma1, gamma2, gamma3, strict: bool = True) -> np.ndarray:
    """J_op = A_op^-1 B_op of the assisted PKM (eq. 13), in table coordinates.

    Maps (rho1_dot, rho2_dot, rho3_dot) in m/s to the velocity of C relative to
    the table in m/s. Shape ``(..., 2, 3)``.

    Args:
        gamma1: Half the angle between the slider axes, rad (arrays broadcast).
        gamma2: Direction of link BC from the table axis, rad.
        gamma3: Direction of link AC from the table axis, rad.
        strict: Raise :class:`PkmError` on non-finite angles and
            :class:`SingularityError` where |sin(gamma2 + gamma3)| <=
            :data:`PARALLEL_TOL` (J_op does not exist there). With
            ``strict=False`` (vectorised maps with their own masks) such
            entries are inf/nan.
    """
    g1, g2, g3 = _angles(strict, gamma1, gamma2, gamma3)
    if strict:
        dist = np.abs(np.sin(g2 + g3))
        if np.any(dist <= PARALLEL_TOL):
            raise SingularityError(
                "parallel",
                f"links AC and BC are parallel (|sin(gamma2 + gamma3)| = {float(dist.min()):.3g}): J_op does not exist",
                float(dist.min()),
            )
    with np.errstate(divide="ignore", invalid="ignore"):
        d = 1.0 / np.sin(g2 + g3)
    ca, cb = np.cos(g1 - g3), np.cos(g1 - g2)
    z = np.zeros_like(g1)
    row1 = np.stack([-np.cos(g2) * ca, np.cos(g3) * cb, z], -1)
    row2 = np.stack([-np.sin(g2) * ca, -np.sin(g3) * cb, -np.sin(g2 + g3)], -1)
    with np.errstate(invalid="ignore"):
        return d[..., None, None] * np.stack([row1, row2], -2)


def J_o(gamma1, gamma2, gamma3, strict: bool = True) -> np.ndarray:
    """J_o = A_o^-1 B_o of the Orthoglide alone (eqs. 2, 3, 9): the first two columns of J_op.

    Shape ``(..., 2, 2)``; in table coordinates (for the fixed table the table
    frame is fixed in the world). ``strict`` as for :func:`J_op`.
    """
    return J_op(gamma1, gamma2, gamma3, strict)[..., :2]


def K_matrix(J) -> np.ndarray:
    """K = J J^T (eq. 14). Shape ``(..., 2, 2)``."""
    J = _real_array(J, "J")
    if J.ndim < 2:
        raise PkmError(f"J must be a matrix or a stack of matrices, got shape {J.shape}")
    return J @ np.swapaxes(J, -1, -2)


def kappa(J, strict: bool = True) -> np.ndarray | float:
    """Condition number kappa = sigma_max / sigma_min of J (eq. 8).

    Works on one matrix or a stack ``(..., m, n)``. Returns ``inf`` where J has
    lost rank (sigma_min = 0, e.g. J_o at a serial singularity). A J with
    non-finite entries raises :class:`PkmError` (``strict=False``: ``nan`` there).
    """
    J = _real_array(J, "J")
    if J.ndim < 2 or 0 in J.shape[-2:]:
        raise PkmError(f"J must be a matrix or a stack of matrices, got shape {J.shape}")
    if strict and not np.isfinite(J).all():
        raise PkmError("J has non-finite entries")
    finite = np.isfinite(J).all(axis=(-2, -1))
    s = np.linalg.svd(np.where(finite[..., None, None], J, 0.0), compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = s[..., 0] / s[..., -1]
    k = np.where(s[..., -1] == 0.0, np.inf, k)
    k = np.where(finite, k, np.nan)
    return float(k) if k.ndim == 0 else k
