"""Generic closed-loop Jacobian from Pinocchio frame and constraint Jacobians.

With the constraint Jacobian J_c (every row, :mod:`pkm.core.constraints`) split into
passive and actuated columns, closure at velocity level gives the minimum-norm

    qdot_p = -J_c,p^+ J_c,a qdot_a,

the pseudo-inverse cutting singular values <= ``RANK_RTOL * sigma_max`` (relative,
:data:`pkm.core.constraints.RANK_RTOL` = 1e-8), and the full joint velocity
``qdot = S qdot_a`` (a floating base held still). The velocity of ``frame``
relative to ``reference`` expressed in ``reference`` is

    v_rel = R_ref^T (J_v,frame - J_v,ref + [p_frame - p_ref]x J_w,ref) qdot
    w_rel = R_ref^T (J_w,frame - J_w,ref) qdot

from LOCAL_WORLD_ALIGNED frame Jacobians, so the result is ``J_rel S``. For the
paper's machine (frame ``tool``, reference ``table``, rows ``xy``: its default task)
this is the paper's J_op (eq. 13), derived without the closed form.

Passive motions left with the actuators locked (the cut null space of J_c,p) are
left out (the minimum-norm solution). As long as there are no more of them than the
robot's idle and undriven motions (:mod:`pkm.core.mobility`) nothing is raised, even
for a frame on an idly spinning body (its spin rate is then taken as 0; an undriven
motion of an under-actuated robot likewise: the minimum-norm Jacobian). With more, the
configuration is a parallel singularity, and where those motions move the requested
rows of ``frame`` its velocity is not determined by the actuators:
:class:`pkm.errors.SingularityError` ``"parallel"``.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pinocchio as pin

from pkm.core.constraints import RANK_RTOL
from pkm.errors import PkmError, SingularityError, UnreachableError
from pkm.util.text import brief

__all__ = ["CLOSURE_TOL", "FRAME_TOL", "ROWS", "closed_loop_jacobian", "closed_loop_jacobians", "passive_map"]

#: Rows of the relative twist (linear x, y, z, angular x, y, z) by name.
ROWS = {"xy": (0, 1), "xyz": (0, 1, 2), "full": (0, 1, 2, 3, 4, 5)}
#: Largest closure residual (m) a configuration may have for a Jacobian to be taken.
CLOSURE_TOL = 1e-8
#: A locked-actuator motion moves the frame when its velocity exceeds this
#: (relative to max(1, largest frame Jacobian entry); m/s or rad/s per unit rate).
FRAME_TOL = 1e-7
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_F64 = np.dtype(np.float64)
_gfj = pin.getFrameJacobian  # bound once
#: Joints that only translate (a reference frame behind only these has a constant rotation).
_TRANSLATIONAL = {
    "JointModelPX",
    "JointModelPY",
    "JointModelPZ",
    "JointModelPrismaticUnaligned",
    "JointModelTranslation",
}


def _singular(ratio: float, k: int | None = None):
    where = f"configuration {k}: " if k is not None else ""
    raise SingularityError(
        "parallel",
        f"{where}the passive joints can move the frame with the actuators locked "
        f"(sigma_min/sigma_max of the passive constraint Jacobian = {ratio:.3g}); "
        "the Jacobian does not exist here",
        distance=float(ratio),
    )


def _passive_map_2x2(blk, Jl: list, act):
    """Rows of -Jp^-1 Ja for a 2 x 2 passive block ``blk`` (see ``robot._block2``) of the
    constraint Jacobian ``Jl`` (nested lists), in closed form on Python floats; None
    when sigma_min/sigma_max <= RANK_RTOL (the general path decides)."""
    a, b, c, d, i0, i1 = blk
    r0, r1 = Jl[i0], Jl[i1]
    det = a * d - b * c
    # sigma_max^2 + sigma_min^2 = |Jp|_F^2 and sigma_max sigma_min = |det|
    f2 = a * a + b * b + c * c + d * d
    smax2 = 0.5 * (f2 + math.sqrt(max(f2 * f2 - 4.0 * det * det, 0.0)))
    ratio = abs(det) / smax2 if smax2 > 0 else 0.0  # sigma_min / sigma_max
    if ratio <= RANK_RTOL:
        return None
    k = -1.0 / det
    return [k * (d * r0[j] - b * r1[j]) for j in act], [k * (a * r1[j] - c * r0[j]) for j in act]


def _passive_map_svd(robot, Jc: np.ndarray):
    """(Sp, N, ratio): the minimum-norm map -Jp^+ Ja with the relative cut, an
    orthonormal basis N of the cut null space of Jp (columns), sigma ratio of the
    smallest kept or first cut singular value."""
    pas = robot.passive_idx_v
    Jp = Jc[:, pas]
    Ja = Jc[:, robot.actuated_idx_v]
    U, s, Vt = np.linalg.svd(Jp, full_matrices=True)
    if not s.size or s[0] == 0.0:
        return np.zeros((pas.size, Ja.shape[1])), Vt.T, 0.0
    k = int(np.sum(s > RANK_RTOL * s[0]))
    Sp = -(Vt[:k].T @ ((U[:, :k].T @ Ja) / s[:k, None]))
    ratio = float(s[k] / s[0]) if k < s.size else (0.0 if k < pas.size else float(s[-1] / s[0]))
    return Sp, Vt[k:].T, ratio


def passive_map(robot, Jc: np.ndarray) -> np.ndarray:
    """``dq_p/dq_a = -J_c,p^+ J_c,a`` (minimum norm, singular values <= RANK_RTOL *
    sigma_max cut) from a constraint Jacobian at a closed configuration.

    Locked-actuator (idle) motions are left out; whether they move a frame is
    decided by :func:`closed_loop_jacobian`.
    """
    pas = robot.passive_idx_v
    if pas.size == 0:
        return np.zeros((0, robot.actuated_idx_v.size))
    return _passive_map_svd(robot, np.asarray(Jc, dtype=float))[0]


class _Plan:
    """Per-thread, per-(frame, reference, rows) precomputation: ids, row selection, and
    whether the reference frame only translates (its support chain is prismatic
    or empty), in which case its rotation is constant and its angular Jacobian zero."""

    __slots__ = ("fid", "rid", "sel", "n", "translational", "Rt_sel", "Jr_rel", "S", "one", "fast", "KT", "S_aug")

    def __init__(self, robot, frame, reference, rows):
        if not isinstance(rows, str) or rows not in ROWS:
            raise PkmError(f"rows must be one of {', '.join(ROWS)}, got {brief(rows)}")
        if not isinstance(reference, str):
            raise PkmError(f"reference must be a frame name or 'world', got {brief(reference)}")
        model = robot.model
        self.fid = robot.frame_id(frame)
        self.rid = None if reference == "world" else robot.frame_id(reference)
        if model.nv == 0:  # Pinocchio crashes in computeJointJacobians of a model without joints
            raise PkmError(f"'{robot.name}' has no joints: it has no Jacobian")
        self.sel = list(ROWS[rows])
        self.n = len(self.sel)  # every ROWS entry is a prefix: rows [:n]
        self.one = model.nv == 1  # Pinocchio returns 1-D Jacobians then
        self.translational = False
        self.Rt_sel = self.Jr_rel = None
        if self.rid is not None:
            j = model.frames[self.rid].parentJoint
            chain = [k for k in model.supports[j] if k > 0]
            if all(model.joints[k].shortname() in _TRANSLATIONAL for k in chain) and len(self.sel) <= 3:
                data = model.createData()
                pin.computeJointJacobians(model, data, pin.neutral(model))
                pin.updateFramePlacements(model, data)
                self.translational = True
                self.Rt_sel = data.oMf[self.rid].rotation.T[self.sel].copy()
                # behind prismatic joints only, the reference's linear Jacobian is constant
                self.Jr_rel = self.Rt_sel @ _frame_jacobian(model, data, self.rid, self.one)[:3]
        na = len(robot.actuated)
        self.S = np.zeros((model.nv, na))  # dq/dq_a, identity on the actuated rows
        self.S[robot.actuated_idx_v, np.arange(na)] = 1.0
        self.fast = None  # set by _plan: the arguments of _fast2, where it applies
        # for _fast2 with a translational reference: J = [K, -I] [S; Jr_rel S] with
        # K = Rt_sel J_f[:3] written into KT (its transpose, (nv + n) x n, the last n rows
        # -I) and S_aug = [S; Jr_rel S] (Jr_rel S is constant: set by _fast_args)
        self.KT = self.S_aug = None


def _fast_args(robot, b, plan: _Plan) -> tuple | None:
    """What :func:`_fast2` reads, unpacked once per call (one '3d' closure, a 2 x 2
    passive block, its residual as a view, a reference that only translates and whose
    Jacobian has no passive columns), or None."""
    na = len(robot.actuated)
    if not (robot._fast2 and na and b.errors is not None and not plan.one and (plan.rid is None or plan.translational)):
        return None
    cm, cd = robot.constraints.models[0], b.constraint_datas[0]
    nv, n = robot.model.nv, plan.n
    p0, p1 = robot._passive_list
    (z,) = robot._zero_list
    if plan.rid is None:
        product = None  # J = Jf[:n] S
    else:
        Jr = cast(np.ndarray, plan.Jr_rel)
        if Jr[:, robot.passive_idx_v].any():  # Jr_rel S would change with S
            return None
        # J = [K, -I] [S; Jr_rel S] with K = Rt_sel Jf[:3] written into the top of KT, its
        # transpose ((nv + n) x n, the last n rows -I); Jr_rel S is constant
        KT = np.zeros((nv + n, n))
        KT[nv:] = -np.eye(n)
        S_aug = np.vstack([plan.S, Jr @ plan.S])
        plan.S = S_aug[:nv]  # a view: the passive rows written by _fast2 are those of S_aug
        RtT6 = np.zeros((6, n))  # Jf^T RtT6 = (Rt_sel Jf[:3])^T
        RtT6[:3] = cast(np.ndarray, plan.Rt_sel).T
        plan.KT, plan.S_aug = KT, S_aug
        product = (RtT6, KT[:nv], KT.T, S_aug)
    S = memoryview(plan.S).cast("B").cast("d")  # type: ignore[arg-type]  # writes into S without numpy's indexing
    act = tuple(robot._actuated_list)
    unrolled = (*act, *(p0 * na + m for m in range(na)), *(p1 * na + m for m in range(na))) if na == 3 else None
    head = (robot.model, b.data, pin.computeJointJacobians, cm.calc, cm.jacobian, cd, b.errors[0], z)
    return (*head, *robot._row_list, p0, p1, act, S, p0 * na, p1 * na, unrolled, plan.fid, plan.S, n, product)


def _plan(robot, b, frame, reference, rows) -> _Plan:
    try:
        plan = b.plans.get((frame, reference, rows))
    except TypeError:  # unhashable (a list as frame): _Plan says what is wrong
        plan = None
    if plan is None:
        plan = _Plan(robot, frame, reference, rows)
        plan.fast = _fast_args(robot, b, plan)
        b.plans[(frame, reference, rows)] = plan
    return plan


def _frame_jacobian(model, data, fid: int, one: bool) -> np.ndarray:
    J = pin.getFrameJacobian(model, data, fid, _LWA)
    return J.reshape(6, 1) if one else J


def _relative(robot, b, plan: _Plan) -> np.ndarray:
    """The relative frame Jacobian J_rel (selected rows x nv) at the placed configuration."""
    model, data = robot.model, b.data
    Jf = _frame_jacobian(model, data, plan.fid, plan.one)
    if plan.rid is None:
        return Jf[plan.sel]
    if plan.translational:
        return plan.Rt_sel @ Jf[:3] - plan.Jr_rel
    Jr = _frame_jacobian(model, data, plan.rid, plan.one)
    Mf = pin.updateFramePlacement(model, data, plan.fid)
    Mr = pin.updateFramePlacement(model, data, plan.rid)
    Rt = Mr.rotation.T
    lin = Jf[:3] - Jr[:3] + pin.skew(Mf.translation - Mr.translation) @ Jr[3:]
    return np.vstack([Rt @ lin, Rt @ (Jf[3:] - Jr[3:])])[plan.sel]


def _check_closed(r: np.ndarray, k: int | None = None) -> None:
    if not float(r @ r) <= CLOSURE_TOL * CLOSURE_TOL:
        where = f"configuration {k} " if k is not None else "configuration "
        raise UnreachableError(
            f"{where}does not close the loops (residual {float(np.linalg.norm(r)):.3g} m "
            f"> {CLOSURE_TOL:g} m); use robot.forward() to get a closed configuration"
        )


def _general(robot, b, plan: _Plan, Jc: np.ndarray, k: int | None = None) -> np.ndarray:
    """J by the SVD path: minimum-norm passive map; parallel singularity only when the
    cut null space moves the requested rows of the frame."""
    Sp, N, ratio = _passive_map_svd(robot, Jc)
    Jrel = _relative(robot, b, plan)
    pas = robot.passive_idx_v
    info = robot.mobility_info
    # more than the idle and undriven motions (those are left at rate 0: the minimum-norm
    # solution): a singularity, if it moves the frame
    if N.shape[1] > info.idle + info.uncontrolled:
        moved = Jrel[:, pas] @ N
        if moved.size and float(np.abs(moved).max()) > FRAME_TOL * max(1.0, float(np.abs(Jrel).max())):
            _singular(ratio, k)
    return Jrel[:, robot.actuated_idx_v] + Jrel[:, pas] @ Sp


def _sumsq(e: list) -> float:
    """|e|^2 as numpy's ``r @ r`` computes it (a sequential sum below 16 entries)."""
    if len(e) >= 16:
        return float(np.dot(e, e))
    s = 0.0
    for x in e:
        s += x * x
    return s


def _fast2(robot, b, plan: _Plan, q: np.ndarray) -> np.ndarray:
    """:func:`_core` where ``plan.fast`` applies, without the stacked buffers (the
    residual read once, from its view; the constraint Jacobian straight from the
    model; the passive map written into ``plan.S`` in place; the products by the
    ``ndarray.dot`` method, without the dispatch of ``np.dot``; with a translational
    reference, ``(Rt_sel J_f - J_r) S`` as one product ``[K, -I] [S; J_r S]``, K written
    in place: the same numbers up to rounding, the sums being taken in another order).
    The zero row of the constraint Jacobian is checked at each call, never assumed."""
    model, data, cjj, calc, jac, cd, err, z, i0, i1, p0, p1, act, S, o0, o1, unrolled, fid, Sa, n, product = plan.fast  # type: ignore[misc]
    cjj(model, data, q)
    calc(model, data, cd)
    e0, e1, e2 = err.tolist()
    if not e0 * e0 + e1 * e1 + e2 * e2 <= CLOSURE_TOL * CLOSURE_TOL:  # |r|^2 as numpy's r @ r
        _check_closed(np.array([e0, e1, e2]))
    J = jac(model, data, cd)
    Jl = J.tolist()
    if any(Jl[z]):  # robot._block2 and _passive_map_2x2, inline
        return _general(robot, b, plan, J)
    r0, r1 = Jl[i0], Jl[i1]
    a, bb, c, d = r0[p0], r0[p1], r1[p0], r1[p1]
    det = a * d - bb * c
    f2 = a * a + bb * bb + c * c + d * d
    if not abs(det) > RANK_RTOL * f2:  # else sigma_min / sigma_max > RANK_RTOL (sigma_max^2 <= f2)
        smax2 = 0.5 * (f2 + math.sqrt(max(f2 * f2 - 4.0 * det * det, 0.0)))
        if (abs(det) / smax2 if smax2 > 0 else 0.0) <= RANK_RTOL:
            return _general(robot, b, plan, J)
    k = -1.0 / det
    if unrolled is not None:  # three actuators: the passive rows of plan.S, unrolled
        j0, j1, j2, u0, u1, u2, w0, w1, w2 = unrolled
        S[u0] = k * (d * r0[j0] - bb * r1[j0])
        S[u1] = k * (d * r0[j1] - bb * r1[j1])
        S[u2] = k * (d * r0[j2] - bb * r1[j2])
        S[w0] = k * (a * r1[j0] - c * r0[j0])
        S[w1] = k * (a * r1[j1] - c * r0[j1])
        S[w2] = k * (a * r1[j2] - c * r0[j2])
    else:
        for m, j in enumerate(act):
            S[o0 + m] = k * (d * r0[j] - bb * r1[j])
            S[o1 + m] = k * (a * r1[j] - c * r0[j])
    Jf = _gfj(model, data, fid, _LWA)
    if product is None:
        return (Jf[:n] if n < 6 else Jf).dot(Sa)
    RtT6, KT_top, KA, S_aug = product
    Jf.T.dot(RtT6, KT_top)  # K^T = (Rt_sel Jf[:3])^T, in place (ndarray.dot: no dispatch)
    return KA.dot(S_aug)  # [K, -I] [S; Jr_rel S] = (Rt_sel Jf[:3] - Jr_rel) S


def _core(robot, b, plan: _Plan, q: np.ndarray, k: int | None = None) -> np.ndarray:
    """J for a validated q: closure check, passive map, relative frame Jacobian."""
    model, data = robot.model, b.data
    stack = robot.constraints
    S = plan.S
    if stack.size:
        r, J = b.r, b.J
        stack.residual_jacobian(model, data, b.constraint_datas, q, r, J, exact=False)
        if not float(r @ r) <= CLOSURE_TOL * CLOSURE_TOL:
            _check_closed(r, k)
        pas = robot.passive_idx_v
        if pas.size:
            rows = None
            if robot._square2:
                Jl = J.tolist()
                blk = robot._block2(Jl)
                if blk is not None:
                    rows = _passive_map_2x2(blk, Jl, robot._actuated_list)
            if rows is None:
                return _general(robot, b, plan, J, k)
            p0, p1 = robot._passive_list
            S[p0] = rows[0]
            S[p1] = rows[1]
    else:
        pin.computeJointJacobians(model, data, q)
    fid, rid, n = plan.fid, plan.rid, plan.n
    Jf = _frame_jacobian(model, data, fid, plan.one)
    if rid is None:
        return Jf[:n] @ S
    if plan.translational:
        return (plan.Rt_sel @ Jf[:3] - plan.Jr_rel) @ S
    Jr = _frame_jacobian(model, data, rid, plan.one)
    Mf = pin.updateFramePlacement(model, data, fid)
    Mr = pin.updateFramePlacement(model, data, rid)
    Rt = Mr.rotation.T
    lin = Jf[:3] - Jr[:3]
    lin += pin.skew(Mf.translation - Mr.translation) @ Jr[3:]
    if n > 3:
        return np.vstack([Rt @ lin, Rt @ (Jf[3:] - Jr[3:])]) @ S
    return Rt[:n] @ (lin @ S)


def closed_loop_jacobian(robot, q, frame=None, reference=None, rows=None) -> np.ndarray:
    """Velocity of ``frame`` relative to ``reference``, in ``reference``, per actuated rate.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        q: A closed configuration (Pinocchio order), e.g. from ``robot.forward``.
        frame: Frame whose velocity is taken (default ``robot.task.frame``).
        reference: Frame it is measured against and expressed in, or ``"world"``
            (default ``robot.task.reference``).
        rows: ``"xy"``, ``"xyz"`` (linear, m/s) or ``"full"`` (linear then
            angular, m/s and rad/s); any other row set of :mod:`pkm.core.task`
            through ``robot.jacobian`` (default ``robot.task.axes``).

    Returns:
        Array (len(rows), n_actuated). For the paper's machine and the defaults,
        J_op of eq. (13). A floating base is held still (relative to a body of the
        robot the result does not depend on its pose).

    Raises:
        PkmError: unknown frame, bad rows, malformed q, a robot without joints.
        UnreachableError: q does not satisfy the closures (residual > CLOSURE_TOL).
        SingularityError: ``parallel`` where passive motions with the actuators
            locked (beyond the idle ones) move the requested rows of the frame.
    """
    if frame is None or reference is None or rows is None:  # the robot's default task
        frame, reference, rows, select = robot._jacobian_key(frame, reference, rows)
        if select is not None:
            return closed_loop_jacobian(robot, q, frame, reference, rows)[select]
    b = robot.buffers()
    try:
        plan = b.plans.get((frame, reference, rows))
    except TypeError:  # unhashable (a list as frame): _Plan says what is wrong
        plan = None
    if plan is None:
        plan = _plan(robot, b, frame, reference, rows)
    if plan.fast is not None:
        if not (
            type(q) is np.ndarray and q.dtype is _F64 and q.shape == robot._shape_q and math.isfinite(sum(q.tolist()))
        ):
            q = robot.check_q(q, copy=False)  # says what is wrong, if anything
        return _fast2(robot, b, plan, q)
    return _core(robot, b, plan, robot.check_q(q, copy=False))


def _skew_stack(d: np.ndarray) -> np.ndarray:
    z = np.zeros(d.shape[0])
    return np.stack(
        [
            np.stack([z, -d[:, 2], d[:, 1]], -1),
            np.stack([d[:, 2], z, -d[:, 0]], -1),
            np.stack([-d[:, 1], d[:, 0], z], -1),
        ],
        -2,
    )


def closed_loop_jacobians(robot, Q, frame=None, reference=None, rows=None) -> np.ndarray:
    """:func:`closed_loop_jacobian` for many configurations (the batch path).

    The loop over configurations only calls Pinocchio and copies its Jacobians
    into preallocated stacks; the closure check, passive map and relative Jacobian
    are then computed for all configurations at once. Configurations whose passive
    block is rank-deficient (idle motions, singularities) go through the
    single-configuration path, with the same results and errors.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        Q: Closed configurations, shape (N, nq).

    Returns:
        Array (N, len(rows), n_actuated).

    Raises:
        PkmError: as :func:`closed_loop_jacobian` (SingularityError, UnreachableError
            included), for the first offending configuration, whose index the message
            names.
    """
    if frame is None or reference is None or rows is None:  # the robot's default task
        frame, reference, rows, select = robot._jacobian_key(frame, reference, rows)
        if select is not None:
            return closed_loop_jacobians(robot, Q, frame, reference, rows)[:, select]
    Q = robot._floats(Q, "configurations")
    if Q.ndim != 2 or Q.shape[1] != robot.model.nq:
        raise PkmError(f"configurations must have shape (N, nq = {robot.model.nq}), got {Q.shape}")
    if not np.isfinite(Q).all():
        raise PkmError(f"configuration {int(np.argwhere(~np.isfinite(Q))[0, 0])} has non-finite entries")
    model = robot.model
    b = robot.buffers()
    plan = _plan(robot, b, frame, reference, rows)
    data, cds, stack = b.data, b.constraint_datas, robot.constraints
    N, nv = Q.shape[0], model.nv
    fid, rid, one = plan.fid, plan.rid, plan.one
    general = rid is not None and not plan.translational
    R = np.empty((N, stack.size))
    JC = np.empty((N, stack.size, nv))
    JF = np.empty((N, 6, nv))
    JR = np.empty((N, 6, nv if rid is not None else 0))  # read only with a reference frame
    if general:
        PD, RR = np.empty((N, 3)), np.empty((N, 3, 3))
    cjj, ufp = pin.computeJointJacobians, pin.updateFramePlacement
    rj = stack.residual_jacobian
    for k in range(N):
        if stack.size:
            rj(model, data, cds, Q[k], R[k], JC[k], exact=False)
        else:
            cjj(model, data, Q[k])
        JF[k] = _frame_jacobian(model, data, fid, one)
        if rid is not None:
            JR[k] = _frame_jacobian(model, data, rid, one)
        if general:
            Mr = ufp(model, data, rid)
            PD[k] = ufp(model, data, fid).translation - Mr.translation
            RR[k] = Mr.rotation
    act, pas = robot.actuated_idx_v, robot.passive_idx_v
    slow = np.zeros(N, dtype=bool)
    if stack.size:
        res = np.sqrt(np.einsum("ij,ij->i", R, R))
        bad = np.flatnonzero(~(res <= CLOSURE_TOL))
        if bad.size:
            _check_closed(R[int(bad[0])], int(bad[0]))
        if pas.size:
            drop = robot._zero_sel is not None and not JC[:, robot._zero_sel].any()
            Jsel = JC[:, robot._row_sel] if drop else JC
            Jp, Ja = Jsel[:, :, pas], Jsel[:, :, act]
            sv = np.linalg.svd(Jp, compute_uv=False)
            s0 = np.where(sv[:, 0] > 0, sv[:, 0], 1.0)
            ratio = np.where(sv[:, 0] > 0, sv[:, -1] / s0, 0.0)
            slow = (ratio <= RANK_RTOL) | (Jp.shape[1] < Jp.shape[2])
            ok = ~slow
            Sp = np.zeros((N, pas.size, act.size))
            if ok.any():
                Sp[ok] = -(
                    np.linalg.solve(Jp[ok], Ja[ok]) if Jp.shape[1] == Jp.shape[2] else np.linalg.pinv(Jp[ok]) @ Ja[ok]
                )
    sel = plan.sel
    if rid is None:
        Jrel = JF[:, sel]
    elif plan.translational:
        Rt_sel = cast(np.ndarray, plan.Rt_sel)  # set for a translational reference
        Jrel = np.einsum("ij,njk->nik", Rt_sel, JF[:, :3] - JR[:, :3])
    else:
        lin = JF[:, :3] - JR[:, :3] + _skew_stack(PD) @ JR[:, 3:]
        Rt = np.swapaxes(RR, 1, 2)
        full = np.concatenate([Rt @ lin, Rt @ (JF[:, 3:] - JR[:, 3:])], axis=1)
        Jrel = full[:, sel]
    out = Jrel[:, :, act]
    if stack.size and pas.size:
        out = out + Jrel[:, :, pas] @ Sp
    for k in np.flatnonzero(slow).tolist():  # rank-deficient passive blocks: the exact single path
        q = Q[k]
        stack.residual_jacobian(model, data, cds, q, b.r, b.J, exact=False)
        out[k] = _general(robot, b, plan, b.J, k)
    return out
