"""Analytic kinematics of the paper's 2-PRR Orthoglide (+ table), vectorized.

Forward kinematics intersects the circles of radius L about A = rho1 r1 and
B = rho2 r2; inverse kinematics puts each slider beyond the foot of the
perpendicular from C to its axis (the working mode of docs/model.md section 2):
``rho_i = C.r_i + sqrt(L^2 - |C|^2 + (C.r_i)^2)``. These are independent of
Pinocchio and serve to cross-check the generic closed-loop machinery.

All positions in m, world frame unless stated; angles in rad.
"""

from __future__ import annotations

import numpy as np

from pkm.errors import PkmError, UnreachableError
from pkm.paper.design import Design
from pkm.paper.frames import slider_axes_world, table_rotation

__all__ = [
    "forward_c",
    "gammas",
    "inverse_rho",
    "joint_values_from_gammas",
    "link_directions",
    "working_mode_rho",
    "working_mode_rho_into",
]


def working_mode_rho(L: float, cc, cr):
    """The working-mode slider position along one axis, the one formula of the inverse
    kinematics (docs/model.md section 2): ``rho = C.r + sqrt(L^2 - |C|^2 + (C.r)^2)``.

    Args:
        L: Link length, m.
        cc: ``|C|^2`` (m^2), array.
        cr: ``C.r`` for the slider axis r (m), array of the same shape.

    Returns:
        ``(rho, reachable)``: rho (m; where unreachable, computed with the square root
        clipped at 0) and the boolean mask ``L^2 - |C|^2 + (C.r)^2 >= 0``.
    """
    disc = L * L - cc + cr * cr
    reachable = disc >= 0
    return cr + np.sqrt(np.maximum(disc, 0.0)), reachable


def working_mode_rho_into(l2_minus_cc, cr, out, work):
    """:func:`working_mode_rho` in place, for the batch kernels: the same operations in
    the same order (so the same bits where reachable), no array allocated.

    Args:
        l2_minus_cc: ``L^2 - |C|^2`` (m^2), array.
        cr: ``C.r`` (m), array broadcasting with ``l2_minus_cc`` to the shape of ``out``.
        out: Float array receiving rho (m); may be ``cr`` itself.
        work: Float array of the shape of ``out`` (overwritten).

    Returns:
        ``out``: rho where ``L^2 - |C|^2 + (C.r)^2 >= 0``, nan elsewhere (so every
        comparison with a slider limit is False there).
    """
    np.multiply(cr, cr, out=work)
    np.add(l2_minus_cc, work, out=work)
    with np.errstate(invalid="ignore"):
        np.sqrt(work, out=work)
    return np.add(cr, work, out=out)


def forward_c(design: Design, rho1, rho2, *, mode: int = +1, strict: bool = True):
    """Point C (world, m) from slider positions rho1, rho2 (m).

    Args:
        design: The design.
        rho1: Slider position of A (m), a scalar or an array.
        rho2: Slider position of B (m), of the same shape as ``rho1``.
        mode: Assembly mode: ``+1`` picks det A_op = sin(gamma2 + gamma3) > 0
            (the paper's), ``-1`` the other intersection.
        strict: Raise :class:`UnreachableError` when the circles do not meet
            (|AB| > 2L) or coincide (A = B); otherwise return nan there.

    Returns:
        Array ``(..., 2)`` of C in world coordinates.
    """
    r1, r2, _ = slider_axes_world(design)
    rho1, rho2 = np.broadcast_arrays(np.asarray(rho1, float), np.asarray(rho2, float))
    if strict and not (np.isfinite(rho1).all() and np.isfinite(rho2).all()):
        raise PkmError(f"slider positions must be finite (m), got rho1={rho1.tolist()}, rho2={rho2.tolist()}")
    A = rho1[..., None] * r1
    B = rho2[..., None] * r2
    AB = B - A
    d2 = np.einsum("...i,...i->...", AB, AB)
    L = design.length
    h2 = L * L - d2 / 4.0
    bad = (h2 < 0) | (d2 == 0)
    if strict and np.any(bad):
        raise UnreachableError(
            f"the loop cannot close at rho1={np.ravel(rho1)[np.argmax(np.ravel(bad))]:.6g} m, "
            f"rho2={np.ravel(rho2)[np.argmax(np.ravel(bad))]:.6g} m: "
            f"|AB| must be in (0, 2L = {2 * L:.6g} m]"
        )
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.sqrt(d2)
        h = np.sqrt(np.where(bad, np.nan, h2))
        u = AB / d[..., None]
    # normal n = u rotated by +90 deg: cross(C-A, C-B) = h*d > 0 for C = M + h*n
    n = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    C = (A + B) / 2.0 + (mode * h)[..., None] * n
    return C


def inverse_rho(design: Design, c_world, *, strict: bool = True):
    """Slider positions (rho1, rho2) in m placing C at ``c_world`` (working mode).

    Args:
        design: The design.
        c_world: Points (..., 2) in world coordinates, m.
        strict: Raise :class:`UnreachableError` when a point is farther than L
            from a slider axis; otherwise return nan there.

    Returns:
        Array ``(..., 2)``: rho1, rho2 (joint limits are not applied here).
    """
    r1, r2, _ = slider_axes_world(design)
    C = np.asarray(c_world, float)
    if C.shape[-1:] != (2,):
        raise PkmError(f"points must have shape (..., 2), got {C.shape}")
    if strict and not np.isfinite(C).all():
        raise PkmError("points C must be finite (m)")
    L = design.length
    cc = np.einsum("...i,...i->...", C, C)
    out = []
    for r in (r1, r2):
        cr = np.asarray(C @ r, float)
        rho, ok = working_mode_rho(L, np.asarray(cc, float), cr)
        if strict and not np.all(ok):
            raise UnreachableError(
                f"point C={np.asarray(C).reshape(-1, 2)[np.argmax(~np.ravel(ok))]} m is farther "
                f"than L = {L} m from a slider axis"
            )
        out.append(np.where(ok, rho, np.nan))
    return np.stack(out, axis=-1)


def link_directions(design: Design, rho1, rho2, c_world):
    """Unit vectors r4 = (C - A)/L and r5 = (C - B)/L in *table* coordinates."""
    r1, r2, _ = slider_axes_world(design)
    rho1, rho2 = np.asarray(rho1, float), np.asarray(rho2, float)
    C = np.asarray(c_world, float)
    R = table_rotation(design)
    r4 = ((C - rho1[..., None] * r1) / design.length) @ R
    r5 = ((C - rho2[..., None] * r2) / design.length) @ R
    return r4, r5


def gammas(design: Design, rho1, rho2, c_world):
    """The paper's pose angles (gamma2, gamma3) in rad from a configuration.

    gamma3 is the direction of AC from the table axis (r4 = (sin g3, cos g3) in T),
    gamma2 that of BC (r5 = (-sin g2, cos g2) in T).
    """
    r4, r5 = link_directions(design, rho1, rho2, c_world)
    g3 = np.arctan2(r4[..., 0], r4[..., 1])
    g2 = np.arctan2(-r5[..., 0], r5[..., 1])
    return g2, g3


def joint_values_from_gammas(design: Design, gamma2, gamma3):
    """Slider positions (rho1, rho2) in m for pose angles gamma2, gamma3 (rad).

    Solves rho1 r1 - rho2 r2 = L (r5 - r4) (docs/model.md section 6), in T.
    """
    g1 = design.gamma1
    g2, g3 = np.broadcast_arrays(np.asarray(gamma2, float), np.asarray(gamma3, float))
    s1, c1 = np.sin(g1), np.cos(g1)
    L = design.length
    rhs_x = L * (-np.sin(g2) - np.sin(g3))
    rhs_y = L * (np.cos(g2) - np.cos(g3))
    # [-s1 -s1; -c1 c1] [rho1; rho2] = rhs
    rho1 = (-rhs_x / s1 - rhs_y / c1) / 2.0
    rho2 = (-rhs_x / s1 + rhs_y / c1) / 2.0
    return rho1, rho2
