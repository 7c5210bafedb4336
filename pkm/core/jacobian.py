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

from pkm.errors import PkmError, SingularityError, UnreachableError
from pkm.core.robot import RANK_RTOL

__all__ = ["CLOSURE_TOL", "ROWS", "closed_loop_jacobian", "closed_loop_jacobians", "passive_map"]

#: Rows of the relative twist (linear x, y, z, angular x, y, z) by name.
ROWS = {"xy": (0, 1), "xyz": (0, 1, 2), "full": (0, 1, 2, 3, 4, 5)}
#: Largest closure residual (m) a configuration may have for a Jacobian to be taken.
CLOSURE_TOL = 1e-8
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Joints that only translate (a reference frame behind only these has a constant rotation).
_TRANSLATIONAL = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned", "JointModelTranslation"}


def _singular(kind_ratio: float):
    raise SingularityError(
        "parallel",
        "the passive joints can move with the actuators locked "
        f"(sigma_min/sigma_max of the passive constraint Jacobian = {kind_ratio:.3g}); "
        "the Jacobian does not exist here",
        distance=float(kind_ratio),
    )


def _passive_map_2x2(Jsel: np.ndarray, p0: int, p1: int, act) -> np.ndarray:
    """-Jp^-1 Ja for a 2 x 2 passive block, in closed form on Python floats (no numpy
    call per entry), with the singular-value ratio test."""
    r0, r1 = Jsel.tolist()
    a, b, c, d = r0[p0], r0[p1], r1[p0], r1[p1]
    det = a * d - b * c
    # sigma_max^2 + sigma_min^2 = |Jp|_F^2 and sigma_max sigma_min = |det|
    f2 = a * a + b * b + c * c + d * d
    smax2 = 0.5 * (f2 + math.sqrt(max(f2 * f2 - 4.0 * det * det, 0.0)))
    ratio = abs(det) / smax2 if smax2 > 0 else 0.0  # sigma_min / sigma_max
    if ratio <= RANK_RTOL:
        _singular(ratio)
    k = -1.0 / det
    return np.array([
        [k * (d * r0[j] - b * r1[j]) for j in act],
        [k * (a * r1[j] - c * r0[j]) for j in act],
    ])


def passive_map(robot, Jc: np.ndarray) -> np.ndarray:
    """``dq_p/dq_a = -J_c,p^+ J_c,a`` from a constraint Jacobian (structural zero rows dropped).

    Raises:
        SingularityError: ``parallel`` when J_c,p has lost rank (the passive
            joints can move with the actuators locked), i.e. its smallest
            singular value is below ``RANK_RTOL`` times its largest.
    """
    Jsel = Jc[robot._row_sel]
    pas = robot.passive_idx_v
    if pas.size == 0:
        return np.zeros((0, robot.actuated_idx_v.size))
    if pas.size == 2 and Jsel.shape[0] == 2:
        return _passive_map_2x2(Jsel, robot._passive_list[0], robot._passive_list[1], robot._actuated_list)
    Jp = Jsel[:, pas]
    Ja = Jsel[:, robot.actuated_idx_v]
    U, s, Vt = np.linalg.svd(Jp, full_matrices=False)
    ratio = s[-1] / s[0] if s[0] > 0 else 0.0
    if Jp.shape[0] < Jp.shape[1] or ratio <= RANK_RTOL:
        _singular(ratio)
    # pseudo-inverse through the SVD already computed
    return -(Vt.T @ ((U.T @ Ja) / s[:, None]))


class _Plan:
    """Per-thread, per-(frame, reference, rows) precomputation: ids, row selection, and
    whether the reference frame only translates (its support chain is prismatic
    or empty), in which case its rotation is constant and its angular Jacobian zero."""

    __slots__ = ("fid", "rid", "sel", "translational", "Rt_sel", "S")

    def __init__(self, robot, frame, reference, rows):
        if rows not in ROWS:
            raise PkmError(f"rows must be one of {', '.join(ROWS)}, got {rows!r}")
        model = robot.model
        self.fid = robot.frame_id(frame)
        self.rid = None if reference == "world" else robot.frame_id(reference)
        self.sel = list(ROWS[rows])
        self.translational = False
        self.Rt_sel = None
        if self.rid is not None:
            j = model.frames[self.rid].parentJoint
            chain = [k for k in model.supports[j] if k > 0]
            if all(model.joints[k].shortname() in _TRANSLATIONAL for k in chain) and len(self.sel) <= 3:
                data = model.createData()
                pin.framesForwardKinematics(model, data, pin.neutral(model))
                self.translational = True
                self.Rt_sel = data.oMf[self.rid].rotation.T[self.sel].copy()
        na = len(robot.actuated)
        self.S = np.zeros((model.nv, na))  # dq/dq_a, identity on the actuated rows
        self.S[robot.actuated_idx_v, np.arange(na)] = 1.0


def _plan(robot, b, frame, reference, rows) -> _Plan:
    key = (frame, reference, rows)
    plan = b.plans.get(key)
    if plan is None:
        plan = b.plans[key] = _Plan(robot, frame, reference, rows)
    return plan


def _core(robot, b, plan: _Plan, q: np.ndarray) -> np.ndarray:
    """J for a validated q: closure check, passive map, relative frame Jacobian."""
    model, data = robot.model, b.data
    pin.computeJointJacobians(model, data, q)
    S = plan.S
    if robot.constraint_models:
        parts = []
        for cm, cd in zip(robot.constraint_models, b.constraint_datas):
            cm.calc(model, data, cd)
            r = cd.constraint_position_error
            if not float(r @ r) <= CLOSURE_TOL * CLOSURE_TOL:
                raise UnreachableError(
                    f"configuration does not close the loops (residual {float(np.linalg.norm(r)):.3g} m "
                    f"> {CLOSURE_TOL:g} m); use robot.forward() to get a closed configuration"
                )
            parts.append(pin.getConstraintJacobian(model, data, cm, cd))
        S[robot.passive_idx_v] = passive_map(robot, parts[0] if len(parts) == 1 else np.vstack(parts))
    fid, rid, sel = plan.fid, plan.rid, plan.sel
    Jf = pin.getFrameJacobian(model, data, fid, _LWA)
    if rid is None:
        return Jf[sel] @ S
    Jr = pin.getFrameJacobian(model, data, rid, _LWA)
    if plan.translational:
        return plan.Rt_sel @ ((Jf[:3] - Jr[:3]) @ S)
    Mf = pin.updateFramePlacement(model, data, fid)
    Mr = pin.updateFramePlacement(model, data, rid)
    Rt = Mr.rotation.T
    lin = Jf[:3] - Jr[:3]
    lin += pin.skew(Mf.translation - Mr.translation) @ Jr[3:]
    if len(sel) > 3:
        return np.vstack([Rt @ lin, Rt @ (Jf[3:] - Jr[3:])])[sel] @ S
    return Rt[sel] @ (lin @ S)


def closed_loop_jacobian(robot, q, frame: str = "tool", reference: str = "table", rows: str = "xy") -> np.ndarray:
    """Velocity of ``frame`` relative to ``reference``, in ``reference``, per actuated rate.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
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
    b = robot.buffers()
    plan = _plan(robot, b, frame, reference, rows)
    return _core(robot, b, plan, robot.check_q(q))


def _skew_stack(d: np.ndarray) -> np.ndarray:
    z = np.zeros(d.shape[0])
    return np.stack([np.stack([z, -d[:, 2], d[:, 1]], -1), np.stack([d[:, 2], z, -d[:, 0]], -1),
                     np.stack([-d[:, 1], d[:, 0], z], -1)], -2)


def closed_loop_jacobians(robot, Q, frame: str = "tool", reference: str = "table", rows: str = "xy") -> np.ndarray:
    """:func:`closed_loop_jacobian` for many configurations (the batch path).

    The loop over configurations only calls Pinocchio and copies its Jacobians
    into preallocated stacks; the closure check, singularity test, passive map
    and relative Jacobian are then computed for all configurations at once.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        Q: Closed configurations, shape (N, nq).

    Returns:
        Array (N, len(rows), n_actuated).

    Raises:
        As :func:`closed_loop_jacobian`, for the first offending configuration,
        whose index the message names.
    """
    Q = np.array(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.model.nq:
        raise PkmError(f"configurations must have shape (N, nq = {robot.model.nq}), got {Q.shape}")
    if not np.isfinite(Q).all():
        raise PkmError(f"configuration {int(np.argwhere(~np.isfinite(Q))[0, 0])} has non-finite entries")
    model = robot.model
    b = robot.buffers()
    plan = _plan(robot, b, frame, reference, rows)
    data, cms, cds = b.data, robot.constraint_models, b.constraint_datas
    N, nv = Q.shape[0], model.nv
    fid, rid = plan.fid, plan.rid
    general = rid is not None and not plan.translational
    offs = np.cumsum([0] + [cm.residualSize() for cm in cms])
    R = np.empty((N, offs[-1]))
    JC = np.empty((N, offs[-1], nv))
    JF = np.empty((N, 6, nv))
    JR = np.empty((N, 6, nv)) if rid is not None else None
    if general:
        PD, RR = np.empty((N, 3)), np.empty((N, 3, 3))
    cjj, calc_jac, frame_jac, ufp = pin.computeJointJacobians, pin.getConstraintJacobian, pin.getFrameJacobian, pin.updateFramePlacement
    for k in range(N):
        cjj(model, data, Q[k])
        for c, (cm, cd) in enumerate(zip(cms, cds)):
            cm.calc(model, data, cd)
            R[k, offs[c]:offs[c + 1]] = cd.constraint_position_error
            JC[k, offs[c]:offs[c + 1]] = calc_jac(model, data, cm, cd)
        JF[k] = frame_jac(model, data, fid, _LWA)
        if rid is not None:
            JR[k] = frame_jac(model, data, rid, _LWA)
        if general:
            Mr = ufp(model, data, rid)
            PD[k] = ufp(model, data, fid).translation - Mr.translation
            RR[k] = Mr.rotation
    act, pas = robot.actuated_idx_v, robot.passive_idx_v
    if cms:
        res = np.sqrt(np.einsum("ij,ij->i", R, R))
        bad = np.flatnonzero(~(res <= CLOSURE_TOL))
        if bad.size:
            k = int(bad[0])
            raise UnreachableError(f"configuration {k} does not close the loops (residual {res[k]:.3g} m > "
                                   f"{CLOSURE_TOL:g} m); use robot.forward() to get a closed configuration")
        Jsel = JC[:, robot._row_sel]
        Jp, Ja = Jsel[:, :, pas], Jsel[:, :, act]
        sv = np.linalg.svd(Jp, compute_uv=False)
        ratio = np.where(sv[:, 0] > 0, sv[:, -1] / np.where(sv[:, 0] > 0, sv[:, 0], 1.0), 0.0)
        bad = np.flatnonzero((ratio <= RANK_RTOL) | (Jp.shape[1] < Jp.shape[2]))
        if bad.size:
            k = int(bad[0])
            raise SingularityError("parallel", f"configuration {k}: the passive joints can move with the actuators "
                                   f"locked (sigma_min/sigma_max = {ratio[k]:.3g})", distance=float(ratio[k]))
        Sp = -(np.linalg.solve(Jp, Ja) if Jp.shape[1] == Jp.shape[2] else np.linalg.pinv(Jp) @ Ja)
    sel = plan.sel
    if rid is None:
        Jrel = JF[:, sel]
    elif plan.translational:
        Jrel = np.einsum("ij,njk->nik", plan.Rt_sel, JF[:, :3] - JR[:, :3])
    else:
        lin = JF[:, :3] - JR[:, :3] + _skew_stack(PD) @ JR[:, 3:]
        Rt = np.swapaxes(RR, 1, 2)
        full = np.concatenate([Rt @ lin, Rt @ (JF[:, 3:] - JR[:, 3:])], axis=1)
        Jrel = full[:, sel]
    out = Jrel[:, :, act]
    if cms and pas.size:
        out = out + Jrel[:, :, pas] @ Sp
    return out
