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


def _skew(p):
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def passive_map(robot, Jc: np.ndarray) -> np.ndarray:
    """``dq_p/dq_a = -J_c,p^+ J_c,a`` from a constraint Jacobian (structural zero rows dropped).

    Raises:
        SingularityError: ``parallel`` when J_c,p has lost rank (the passive
            joints can move with the actuators locked), i.e. its smallest
            singular value is below ``RANK_RTOL`` times its largest.
    """
    J = Jc[robot.constraint_rows]
    Jp = J[:, robot.passive_idx_v]
    Ja = J[:, robot.actuated_idx_v]
    if Jp.shape[1] == 0:
        return np.zeros((0, Ja.shape[1]))
    U, s, Vt = np.linalg.svd(Jp, full_matrices=False)
    ratio = s[-1] / s[0] if s[0] > 0 else 0.0
    if Jp.shape[0] < Jp.shape[1] or ratio <= RANK_RTOL:
        raise SingularityError(
            "parallel",
            f"the passive joints can move with the actuators locked "
            f"(sigma_min/sigma_max of the passive constraint Jacobian = {ratio:.3g}); "
            "the Jacobian does not exist here",
            distance=float(ratio),
        )
    # pseudo-inverse through the SVD already computed
    return -(Vt.T @ ((U.T @ Ja) / s[:, None]))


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
    if rows not in ROWS:
        raise PkmError(f"rows must be one of {', '.join(ROWS)}, got {rows!r}")
    q = robot.check_q(q)
    fid = robot.frame_id(frame)
    rid = None if reference == "world" else robot.frame_id(reference)
    model, b = robot.model, robot.buffers()
    data = b.data
    if robot.constraint_models:
        Jc = robot.constraint_jacobian(q, b)
        res = max(float(np.linalg.norm(cd.constraint_position_error)) for cd in b.constraint_datas)
        if res > CLOSURE_TOL:
            raise UnreachableError(
                f"configuration does not close the loops (residual {res:.3g} m > {CLOSURE_TOL:g} m); "
                "use robot.forward() to get a closed configuration"
            )
        S_p = passive_map(robot, Jc)
    else:
        pin.computeJointJacobians(model, data, q)
        S_p = np.zeros((0, len(robot.actuated)))
    Mf = pin.updateFramePlacement(model, data, fid)
    Jf = pin.getFrameJacobian(model, data, fid, _LWA)
    if rid is None:
        Jrel = Jf
    else:
        Mr = pin.updateFramePlacement(model, data, rid)
        Jr = pin.getFrameJacobian(model, data, rid, _LWA)
        Rt = Mr.rotation.T
        lin = Jf[:3] - Jr[:3] + _skew(Mf.translation - Mr.translation) @ Jr[3:]
        Jrel = np.vstack([Rt @ lin, Rt @ (Jf[3:] - Jr[3:])])
    sel = list(ROWS[rows])
    Jsel = Jrel[sel]
    return Jsel[:, robot.actuated_idx_v] + Jsel[:, robot.passive_idx_v] @ S_p
