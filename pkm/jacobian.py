"""Generic closed-loop Jacobian from Pinocchio frame and constraint Jacobians.

With the constraint Jacobian J_c split into passive and actuated columns,
closure at velocity level gives ``qdot_p = -J_c,p^+ J_c,a qdot_a`` and the
full joint velocity ``qdot = S qdot_a``. The velocity of ``frame`` relative to
``reference`` expressed in ``reference`` is

    v_rel = R_ref^T (J_v,frame - J_v,ref + [p_frame - p_ref]x J_w,ref) qdot
    w_rel = R_ref^T (J_w,frame - J_w,ref) qdot

from LOCAL_WORLD_ALIGNED frame Jacobians, so the result is ``J_rel S``. For the
paper's machine (frame ``tool``, reference ``table``, rows ``xy``) this is the
paper's J_op (eq. 13), derived without the closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .errors import PkmError, SingularityError, UnreachableError
from .robot import RANK_RTOL

__all__ = ["CLOSURE_TOL", "ROWS", "closed_loop_jacobian", "passive_map"]

#: Rows of the relative twist (linear x, y, z, angular x, y, z) by name.
ROWS = {"xy": (0, 1), "xyz": (0, 1, 2), "full": (0, 1, 2, 3, 4, 5)}
#: Largest closure residual (m) a configuration may have for a Jacobian to be taken.
CLOSURE_TOL = 1e-8
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _singular(kind_ratio: float):
    raise SingularityError(
        "parallel",
        "the passive joints can move with the actuators locked "
        f"(sigma_min/sigma_max of the passive constraint Jacobian = {kind_ratio:.3g}); "
        "the Jacobian does not exist here",
        distance=float(kind_ratio),
    )


def _passive_map_2x2(Jp: np.ndarray, Ja: np.ndarray) -> np.ndarray:
    """-Jp^-1 Ja for a 2x2 Jp in closed form, with the singular-value ratio test."""
    a, b, c, d = Jp.ravel().tolist()
    det = a * d - b * c
    # sigma_max^2 + sigma_min^2 = |Jp|_F^2 and sigma_max sigma_min = |det|
    f2 = a * a + b * b + c * c + d * d
    disc = math.sqrt(max(f2 * f2 - 4.0 * det * det, 0.0))
    smax2 = 0.5 * (f2 + disc)
    ratio = abs(det) / smax2 if smax2 > 0 else 0.0  # sigma_min / sigma_max
    if ratio <= RANK_RTOL:
        _singular(ratio)
    k = -1.0 / det
    return np.array([[d * k, -b * k], [-c * k, a * k]]) @ Ja


def passive_map(robot, Jc: np.ndarray) -> np.ndarray:
    """``dq_p/dq_a = -J_c,p^+ J_c,a`` from a constraint Jacobian (structural zero rows dropped).

    Raises:
        SingularityError: ``parallel`` when J_c,p has lost rank (the passive
            joints can move with the actuators locked), i.e. its smallest
            singular value is below ``RANK_RTOL`` times its largest.
    """
    Jsel = Jc[robot._row_sel]
    Jp = Jsel[:, robot.passive_idx_v]
    Ja = Jsel[:, robot.actuated_idx_v]
    if Jp.shape[1] == 0:
        return np.zeros((0, Ja.shape[1]))
    if Jp.shape == (2, 2):
        return _passive_map_2x2(Jp, Ja)
    U, s, Vt = np.linalg.svd(Jp, full_matrices=False)
    ratio = s[-1] / s[0] if s[0] > 0 else 0.0
    if Jp.shape[0] < Jp.shape[1] or ratio <= RANK_RTOL:
        _singular(ratio)
    # pseudo-inverse through the SVD already computed
    return -(Vt.T @ ((U.T @ Ja) / s[:, None]))


def _plan(robot, b, frame, reference, rows):
    key = (frame, reference, rows)
    plan = b.plans.get(key)
    if plan is None:
        if rows not in ROWS:
            raise PkmError(f"rows must be one of {', '.join(ROWS)}, got {rows!r}")
        fid = robot.frame_id(frame)
        rid = None if reference == "world" else robot.frame_id(reference)
        plan = b.plans[key] = (fid, rid, list(ROWS[rows]))
    return plan


def closed_loop_jacobian(robot, q, frame: str = "tool", reference: str = "table", rows: str = "xy") -> np.ndarray:
    """Velocity of ``frame`` relative to ``reference``, in ``reference``, per actuated rate.

    Args:
        robot: A :class:`pkm.robot.ClosedLoopRobot`.
        q: A closed configuration (Pinocchio order), e.g. from ``robot.forward``.
        frame: Frame whose velocity is taken (default ``tool``, point C).
        reference: Frame it is measured against and expressed in (default
            ``table``, the paper's T), or ``"world"``.
        rows: ``"xy"``, ``"xyz"`` (linear, m/s) or ``"full"`` (linear then
            angular, m/s and rad/s).

    Returns:
        Array (len(rows), n_actuated). For the paper's machine and the defaults,
        J_op of eq. (13).

    Raises:
        PkmError: unknown frame, bad rows, malformed q.
        UnreachableError: q does not satisfy the closures (residual > CLOSURE_TOL).
        SingularityError: q is at a parallel singularity.
    """
    model, b = robot.model, robot.buffers()
    fid, rid, sel = _plan(robot, b, frame, reference, rows)
    q = robot.check_q(q)
    data = b.data
    pin.computeJointJacobians(model, data, q)
    if robot.constraint_models:
        parts = []
        for cm, cd in zip(robot.constraint_models, b.constraint_datas):
            cm.calc(model, data, cd)
            r = cd.constraint_position_error
            if float(r @ r) > CLOSURE_TOL * CLOSURE_TOL:
                raise UnreachableError(
                    f"configuration does not close the loops (residual {float(np.linalg.norm(r)):.3g} m "
                    f"> {CLOSURE_TOL:g} m); use robot.forward() to get a closed configuration"
                )
            parts.append(pin.getConstraintJacobian(model, data, cm, cd))
        Jc = parts[0] if len(parts) == 1 else np.vstack(parts)
        S = b.plans.get("S")
        if S is None:  # dq/dq_a, identity on the actuated rows
            S = b.plans["S"] = np.zeros((model.nv, len(robot.actuated)))
            S[robot.actuated_idx_v, np.arange(len(robot.actuated))] = 1.0
        S[robot.passive_idx_v] = passive_map(robot, Jc)
    Mf = pin.updateFramePlacement(model, data, fid)
    Jf = pin.getFrameJacobian(model, data, fid, _LWA)
    if rid is None:
        Jrel = Jf[sel]
    else:
        Mr = pin.updateFramePlacement(model, data, rid)
        Jr = pin.getFrameJacobian(model, data, rid, _LWA)
        Rt = Mr.rotation.T
        lin = Jf[:3] - Jr[:3]
        lin += pin.skew(Mf.translation - Mr.translation) @ Jr[3:]
        if len(sel) > 3:
            Jrel = np.vstack([Rt @ lin, Rt @ (Jf[3:] - Jr[3:])])
        else:
            Jrel = Rt[sel] @ lin
    if not robot.constraint_models:
        return Jrel[:, robot.actuated_idx_v]
    return Jrel @ S
