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

from pkm.core.constraints import RANK_RTOL, GramWork, gram_solve, passive_plan, zero_rows_vanish
from pkm.core.task import axis_indices
from pkm.errors import PkmError, SingularityError, UnreachableError
from pkm.util.text import brief

__all__ = ["CLOSURE_TOL", "FRAME_TOL", "closed_loop_jacobian", "closed_loop_jacobians", "passive_map"]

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

    __slots__ = (
        "fid",
        "rid",
        "sel",
        "n",
        "prefix",
        "translational",
        "Rt_sel",
        "Jr_rel",
        "S",
        "one",
        "fast",
        "KT",
        "S_aug",
        "work",
    )

    def __init__(self, robot, frame, reference, rows):
        sel = axis_indices(rows)  # PkmError for rows that are not task rows
        if not isinstance(reference, str):
            raise PkmError(f"reference must be a frame name or 'world', got {brief(reference)}")
        model = robot.model
        self.fid = robot.frame_id(frame)
        self.rid = None if reference == "world" else robot.frame_id(reference)
        if model.nv == 0:  # Pinocchio crashes in computeJointJacobians of a model without joints
            raise PkmError(f"'{robot.name}' has no joints: it has no Jacobian")
        self.sel = list(sel)
        self.n = len(self.sel)
        self.prefix = self.sel == list(range(self.n))  # rows [:n]: a view of the frame Jacobian
        self.one = model.nv == 1  # Pinocchio returns 1-D Jacobians then
        self.translational = False
        self.Rt_sel = self.Jr_rel = None
        if self.rid is not None:
            j = model.frames[self.rid].parentJoint
            chain = [k for k in model.supports[j] if k > 0]
            if all(model.joints[k].shortname() in _TRANSLATIONAL for k in chain) and max(self.sel) < 3:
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
        self.work: GramWork | None = None  # this thread's Gram buffers (made by _passive_rows)


def _fast_args(robot, b, plan: _Plan) -> tuple | None:
    """What :func:`_fast2` reads, unpacked once per call (one '3d' closure, a 2 x 2
    passive block, its residual as a view, a reference that only translates and whose
    Jacobian has no passive columns), or None."""
    na = len(robot.actuated)
    if not (
        robot._fast2
        and na
        and b.errors is not None
        and not plan.one
        and plan.prefix
        and (plan.rid is None or plan.translational)
    ):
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
        try:
            b.plans[(frame, reference, rows)] = plan
        except TypeError:  # rows given as a list: planned again at each call
            pass
    return plan


def _frame_jacobian(model, data, fid: int, one: bool) -> np.ndarray:
    J = pin.getFrameJacobian(model, data, fid, _LWA)
    return J.reshape(6, 1) if one else J


def _relative(robot, b, plan: _Plan) -> np.ndarray:
    """The relative frame Jacobian J_rel (selected rows x nv) at the placed configuration."""
    model, data = robot.model, b.data
    Jf = _frame_jacobian(model, data, plan.fid, plan.one)
    if plan.rid is None:
        return Jf[: plan.n] if plan.prefix else Jf[plan.sel]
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


def _passive_rows(robot, J: np.ndarray, plan: _Plan | None = None) -> np.ndarray | list | None:
    """The passive rows of S = dq/dq_a from the constraint Jacobian J at a closed
    configuration where this needs no singularity decision, else None (then
    :func:`_general` decides): the 2 x 2 closed form (robots with ``_square2``), or
    -J_p^+ J_a by one factorisation of the Gram matrix (:func:`pkm.core.constraints.gram_solve`)
    where J_p has full rank on its smaller side and its null space holds no more than
    the idle and undriven motions (left at rate 0: the minimum-norm solution). ``plan``
    (per thread) keeps the Gram buffers."""
    if robot._square2:
        Jl = J.tolist()
        blk = robot._block2(Jl)
        if blk is not None:
            return _passive_map_2x2(blk, Jl, robot._actuated_list)
    sh = robot.__dict__.get("_passive_plan") or passive_plan(robot)
    info = robot.mobility_info
    if not sh.gram or (sh.dual and sh.n - sh.m > info.idle + info.uncontrolled):
        return None  # more null motions than the idle and undriven ones: the SVD decides
    if sh.rows is not None:
        if not zero_rows_vanish(sh, J):  # rows zero by structure are not zero here: the SVD decides
            return None
        J = J[sh.rows]
    work = None
    if plan is not None and not (sh.m == sh.n):
        work = plan.work
        if work is None:
            plan.work = work = GramWork(sh)
    cols, act = sh.cols, robot.actuated_idx_v
    Jp = J[:, cols] if type(cols) is slice else J.take(cols, 1, None, "clip")  # indices valid by construction
    X, _ = gram_solve(sh, Jp, J.take(act, 1, None, "clip"), 0.0, True, work)
    return None if X is None else -X


def _core(robot, b, plan: _Plan, q: np.ndarray, k: int | None = None) -> np.ndarray:
    """J for a validated q: closure check, passive map, relative frame Jacobian."""
    model, data = robot.model, b.data
    stack = robot.constraints
    S = plan.S
    if stack.size:
        r, J = b.r, b.J
        stack.residual_jacobian(model, data, b.constraint_datas, q, r, J, exact=False)
        if not float(r.dot(r)) <= CLOSURE_TOL * CLOSURE_TOL:
            _check_closed(r, k)
        if robot.passive_idx_v.size:
            rows = _passive_rows(robot, J, plan)
            if rows is None:
                return _general(robot, b, plan, J, k)
            if type(rows) is tuple:  # the 2 x 2 closed form: two lists
                p0, p1 = robot._passive_list
                S[p0] = rows[0]
                S[p1] = rows[1]
            else:
                S[robot.passive_idx_v] = rows
    else:
        pin.computeJointJacobians(model, data, q)
    return _relative(robot, b, plan).dot(S)


def closed_loop_jacobian(robot, q, frame=None, reference=None, rows=None) -> np.ndarray:
    """Velocity of ``frame`` relative to ``reference``, in ``reference``, per actuated rate.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        q: A closed configuration (Pinocchio order), e.g. from ``robot.forward``.
        frame: Frame whose velocity is taken (default ``robot.task.frame``).
        reference: Frame it is measured against and expressed in, or ``"world"``
            (default ``robot.task.reference``).
        rows: Task rows in any spelling of :func:`pkm.core.task.parse_axes`:
            ``"xy"``, ``"xyz"`` (linear, m/s), ``"full"`` (linear then angular, m/s
            and rad/s), ``"x,y,rz"``, ``("x", "rz")``; the result has these rows,
            in that order (default ``robot.task.axes``).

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
        frame, reference, rows = robot._jacobian_key(frame, reference, rows)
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


def closed_loop_jacobians(robot, Q, frame=None, reference=None, rows=None) -> np.ndarray:
    """:func:`closed_loop_jacobian` for many configurations (the batch path).

    One plan (frame ids, row selection, passive index plan) and this thread's
    buffers for all configurations, each through the single-configuration path (the
    same numbers, the same decisions), written into one preallocated array.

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
        frame, reference, rows = robot._jacobian_key(frame, reference, rows)
    Q = robot._floats(Q, "configurations")
    if Q.ndim != 2 or Q.shape[1] != robot.model.nq:
        raise PkmError(f"configurations must have shape (N, nq = {robot.model.nq}), got {Q.shape}")
    if not np.isfinite(Q).all():
        raise PkmError(f"configuration {int(np.argwhere(~np.isfinite(Q))[0, 0])} has non-finite entries")
    b = robot.buffers()
    plan = _plan(robot, b, frame, reference, rows)
    out = np.empty((Q.shape[0], plan.n, len(robot.actuated)))
    fast = plan.fast is not None
    for k in range(Q.shape[0]):
        q = Q[k]
        if fast:
            try:
                out[k] = _fast2(robot, b, plan, q)
            except PkmError:
                _core(robot, b, plan, q, k)  # the same error, naming the configuration
                raise
        else:
            out[k] = _core(robot, b, plan, q, k)
    return out
