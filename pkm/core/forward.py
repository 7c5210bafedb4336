"""Closed-loop forward kinematics: damped least squares on the stacked closure residual.

Generic for any loaded robot. The actuated coordinates (and a floating base's pose)
are held; the passive ones are moved by Levenberg-Marquardt steps on the full
stacked residual r (every row of every closure, :mod:`pkm.core.constraints`) with
its exact Jacobian J:

    dq_p = -V diag(s / (s^2 + lambda)) U^T r,    J_p = U diag(s) V^T,

so every step lies in the row space of J_p (minimum norm: idle motions, and the
undriven motions of an under-actuated robot, stay where the seed put them). The step
is computed by one factorisation, an LU solve of the Gram matrix of the smaller side
of J_p (:func:`pkm.core.constraints.gram_solve`), or the SVD where J_p has redundant
rows or the solve is (near) singular. lambda = 0 (Gauss-Newton, singular values below
``RANK_RTOL * s_max`` cut) while the residual norm decreases, unless the first
Gauss-Newton step of an attempt exceeds the step cap (then lambda starts at
``_LAM_START |J_p|_F^2``); on a rejected step lambda grows (by a factor that doubles
at each rejection in a row); at an accepted damped step it follows Nielsen's gain-ratio
rule (divided by up to 3), and the step shrinks towards steepest descent where needed,
so the iteration converges from far away (metres, rotations near pi). Each step is also capped to
``_MAX_STEP`` (rad or m) per coordinate. An attempt stalls when lambda is exhausted,
|r|^2 decreased by less than 0.1 % in 10 iterations, or after ``max_iter``
iterations; it then restarts from the seed perturbed at random (fixed random seeds:
results are reproducible), at most :data:`RESTARTS` times, and gives up early when
three attempts end at the same nonzero residual (the least-squares minimum of an
unreachable input).
The seed picks the assembly mode: the first attempt starts there.

A result is returned only when the full residual norm is <= :data:`ACCEPT_TOL` and
every passive joint with finite limits is inside them (a revolute one is moved by
2 pi k into its range when that puts it inside); joints without limits (infinite,
or URDF's [0, 0]) are left as solved.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from pkm.core import hooks
from pkm.core.constraints import RANK_RTOL, GramWork, gram_solve, jlog6_rows, passive_plan, zero_rows_vanish
from pkm.core.joints import REVOLUTE
from pkm.core.native import forward_lane
from pkm.errors import PkmError, UnreachableError
from pkm.util.text import brief

__all__ = ["ACCEPT_TOL", "MAX_ITER", "RESTARTS", "default_seed", "forward_many", "solve_closure"]

#: Largest closure residual (m) ever returned by :func:`solve_closure`.
ACCEPT_TOL = 1e-10
_ACCEPT2 = ACCEPT_TOL * ACCEPT_TOL
#: Largest ``max_iter`` accepted.
MAX_ITER = 10000
#: Restarts from perturbed seeds after a stalled attempt.
RESTARTS = 6
_MAX_STEP = 0.5  # rad or m per step and passive coordinate
_STALL_WINDOW = 10  # iterations
_STALL_DECREASE = 1e-3  # least relative decrease of |r|^2 over a window
#: Trial points from a point with |r|^2 <= _PLACE_ONLY * tol are placed without joint
#: Jacobians (quadratic convergence expected to reach tol there: see _iterate2). Time only.
_PLACE_ONLY = 1e-2
_RESTART_SPREAD = (0.3, 1.0, 2.0, 3.0, 3.0, 3.0)  # rad or m, std of the restart perturbations
_TWO_PI = 2.0 * math.pi
#: |r|^2 (m^2) above which the '6d' rows use the exact derivative of log6 in the step;
#: below, Pinocchio's constraint Jacobian (its rows times Jlog6^-1 = I + O(|r|): the same
#: row and null spaces, hence the same minimum-norm behaviour, and quadratic convergence).
_EXACT_ABOVE = 1e-2
#: lambda (relative to |J_p|_F^2) of an attempt whose first Gauss-Newton step exceeds
#: ``_MAX_STEP``: the step is then damped from the start (from the neutral configuration
#: of the community bipeds, 30 draws within +-0.1 rad: 15 / 24 steps on cassie_like /
#: digit_like_2legs_6D instead of 42 / 87 with restarts; 1e-4 gave 27 / 22, 5e-4 19 / 45).
_LAM_START = 3e-4


def default_seed(robot, actuated: np.ndarray) -> np.ndarray:
    """Seed for :func:`solve_closure` without one (:func:`pkm.core.hooks.default_seed`):
    the robot's own seed function (the paper's machine: its working mode), else a
    registered one, else home continued to the values (home's assembly mode,
    :mod:`pkm.core.home`), else the actuated values in the neutral configuration.

    Raises:
        UnreachableError: from a seed function (e.g. the paper's circles do not meet).
    """
    return hooks.default_seed(robot, actuated)


def passive_limits(robot) -> tuple:
    """(idx_q, lower, upper, revolute, name) of each passive 1-dof joint with finite
    limits (infinite limits and URDF's lower = upper = 0 mean none)."""
    cached = robot.__dict__.get("_passive_limits")
    if cached is not None:
        return cached
    m = robot.model
    held = set(robot.actuated_idx_q.tolist()) | set(robot.base_idx_q.tolist())
    found = []
    for j in range(1, m.njoints):
        jm = m.joints[j]
        if jm.nq != 1 or jm.idx_q in held:
            continue
        lo, hi = float(m.lowerPositionLimit[jm.idx_q]), float(m.upperPositionLimit[jm.idx_q])
        if lo == hi or not (math.isfinite(lo) and math.isfinite(hi)):
            continue
        found.append((jm.idx_q, lo, hi, jm.shortname() in REVOLUTE, m.names[j]))
    robot.__dict__["_passive_limits"] = out = tuple(found)
    return out


def wrap_into(v: float, lo: float, hi: float) -> float | None:
    """A revolute angle ``v`` (rad) moved by 2 pi k into [lo, hi] (1e-9 slack, clipped),
    or None where no turn brings it there. Shared by forward and inverse kinematics."""
    w = lo + math.fmod(v - lo, _TWO_PI)
    if w < lo:
        w += _TWO_PI
    if w <= hi + 1e-9:
        return min(w, hi)
    if w - _TWO_PI >= lo - 1e-9:
        return max(w - _TWO_PI, lo)
    return None


def _fit_limits(limits, q: np.ndarray):
    """Bring q into the passive limits in place (revolutes by 2 pi k); the first
    violation (name, value, lo, hi) that cannot be fixed, else None."""
    ql = q.tolist()  # Python floats: the same values, cheaper comparisons
    for i, lo, hi, revolute, name in limits:
        v = ql[i]
        if lo - 1e-9 <= v <= hi + 1e-9:
            continue
        if revolute:
            w = wrap_into(v, lo, hi)
            if w is not None:
                q[i] = w
                continue
        return name, float(v), lo, hi
    return None


def _options(tol, max_iter) -> float:
    if type(tol) is float and type(max_iter) is int and 0.0 < tol < 1e300 and 1 <= max_iter <= MAX_ITER:
        return min(tol, ACCEPT_TOL)  # the common case, checked below otherwise
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or not 1 <= max_iter <= MAX_ITER:
        raise PkmError(f"max_iter must be an integer in [1, {MAX_ITER}], got {brief(max_iter)}")
    if (
        isinstance(tol, bool)
        or not isinstance(tol, (int, float, np.floating, np.integer))
        or not (abs(tol) < 1e300 and math.isfinite(tol) and tol > 0)
    ):
        raise PkmError(f"tol must be a positive number (m), got {brief(tol)}")
    return min(float(tol), ACCEPT_TOL)


def base_configuration(robot, base_pose) -> np.ndarray | None:
    """The 7 coordinates [x, y, z, qx, qy, qz, qw] of a floating base's pose (identity
    when ``base_pose`` is None), or None for a fixed-base robot.

    Raises:
        PkmError: ``base_pose`` given for a fixed-base robot; not an SE3 or 7 finite
            numbers with a unit quaternion (|q| within 1e-6 of 1; normalized).
    """
    if not robot.floating:
        if base_pose is not None:
            raise PkmError(f"base_pose applies only to robots with a free-flyer root; '{robot.name}' has a fixed base")
        return None
    if base_pose is None:
        return np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    if isinstance(base_pose, pin.SE3):
        v = np.array(pin.SE3ToXYZQUAT(base_pose), dtype=float)
    else:
        v = robot._floats(base_pose, "base_pose").reshape(-1)
        if v.size != 7:
            raise PkmError(f"base_pose must be a pin.SE3 or 7 numbers [x, y, z, qx, qy, qz, qw], got {v.size}")
    if not np.isfinite(v).all():
        raise PkmError(f"base_pose has non-finite entries: {brief(v)}")
    n = float(np.linalg.norm(v[3:]))
    if abs(n - 1.0) > 1e-6:
        raise PkmError(f"base_pose quaternion must have norm 1, got {n:.6g}")
    v[3:] /= n
    return v


def _gn2(a: float, b: float, c: float, d: float, e0: float, e1: float) -> tuple[float, float, float] | None:
    """The Gauss-Newton step of a 2 x 2 block [[a, b], [c, d]] for the residual rows
    (e0, e1), on Python floats, and |block|_F^2; None when |det| <= 1e-10 |block|_F^2
    (the general step decides). The one implementation of the 2 x 2 step (used by
    :func:`_step` and :func:`_iterate2`)."""
    det = a * d - b * c
    f2 = a * a + b * b + c * c + d * d
    if abs(det) > 1e-10 * f2:
        return (b * e1 - d * e0) / det, (c * e0 - a * e1) / det, f2
    return None


def _step(
    robot, J: np.ndarray, r: np.ndarray, lam: float, f2: float, work: tuple | None = None
) -> tuple[np.ndarray | list[float], float]:
    """The damped least-squares step on the passive coordinates, and the scale of
    lambda: |J_p|_F^2 (the trace of the Gram matrix, the sum of the squared singular
    values). The step is a list of two floats when the 2 x 2 closed form applies.

    One factorisation: the Gram matrix of the smaller side of J_p (J_p J_p^T when J_p
    has no more rows than columns, then dq = -J_p^T (J_p J_p^T + lambda I)^-1 r, the
    minimum-norm step; else dq = -(J_p^T J_p + lambda I)^-1 J_p^T r) solved by
    Cholesky (:func:`pkm.core.constraints.gram_solve`). Where J_p has no generic full
    rank on its smaller side (redundant rows), or the solve fails or is not finite, the
    SVD step: lambda = 0 cuts singular values <= ``RANK_RTOL * s_max`` (the minimum-norm
    least-squares step), lambda > 0 gives V diag(s / (s^2 + lambda)) U^T r. Rows of J
    that are zero at this configuration (structurally zero rows, checked exactly) are
    left out: they move nothing.

    Args:
        J: The constraint Jacobian (rows x nv), or, with ``work[0]`` True, its passive
            block J_p itself (what :func:`_attempt` fills where no row is structurally
            zero and there is no 2 x 2 closed form).
        f2: |r|^2.
        work: (J is J_p, the J_p buffer, the plan's :class:`GramWork`) from
            :func:`_solver_state`, or None.
    """
    if lam == 0.0 and robot._square2:
        blk = robot._block2(J.tolist())
        if blk is not None:  # two passive joints, two rows that are not zero here: 2 x 2 closed form
            a, b, c, d, i0, i1 = blk
            gn = _gn2(a, b, c, d, float(r[i0]), float(r[i1]))
            if gn is not None:
                return [gn[0], gn[1]], gn[2]
    sh = robot.__dict__.get("_passive_plan") or passive_plan(robot)
    gram = sh.gram
    direct, Jpb, gw = work if work is not None else (False, None, None)
    if direct:
        Jp = J
    else:
        if sh.rows is not None:
            if zero_rows_vanish(sh, J):
                J, r = J[sh.rows], r[sh.rows]
                f2 = float(r.dot(r))
            else:  # rows zero by structure are not zero here: every row, by the SVD
                gram = False
        cols = sh.cols
        Jp = (
            J[:, cols]
            if Jpb is None or type(cols) is slice or J.shape[0] != Jpb.shape[0]
            else J.take(cols, 1, Jpb, "clip")
        )
    if gram:
        dq, scale = gram_solve(sh, Jp, r, lam, False, gw, f2, quiet=True)
        if scale == 0.0:
            return np.zeros(sh.n), 0.0
        if dq is not None:
            return -dq, scale
    U, s, Vt = np.linalg.svd(Jp, full_matrices=False)
    if not s.size or s[0] == 0.0:
        return np.zeros(sh.n), 0.0
    if lam > 0.0:
        inv = s / (s * s + lam)
    else:
        inv = np.where(s > RANK_RTOL * s[0], 1.0 / np.where(s > 0, s, 1.0), 0.0)
    return -(Vt.T @ (inv * (U.T @ r))), float(s @ s)


def _fast_state(robot, b) -> tuple:
    """What :func:`_iterate2` reads, unpacked once per thread (kept in ``b.fast2``)."""
    cm, cd = robot.constraints.models[0], b.constraint_datas[0]
    p0, p1 = robot._passive_list
    (z,) = robot._zero_list
    i0, i1 = robot._row_list
    head = (robot.model, b.data, pin.computeJointJacobians, pin.forwardKinematics, cm.calc, cm.jacobian, cd)
    b.fast2 = state = (*head, b.errors[0], p0, p1, z, i0, i1, [0.0] * robot.model.nv)
    return state


def _attempt2(robot, q: np.ndarray, tol2: float, max_iter: int, b) -> tuple[np.ndarray, float]:
    """:func:`_attempt` for robots with ``_fast2`` (one '3d' closure, two passive
    coordinates, two rows not structurally zero, q = v coordinates): the same
    iteration, steps and decisions, the same numbers bit for bit (see :func:`_iterate2`).
    q is not modified."""
    q = q.copy()
    p0, p1 = robot._passive_list
    ql = q.tolist()
    qs, f2, _, _ = _iterate2(robot, q, memoryview(q), ql[p0], ql[p1], tol2, max_iter, b)  # type: ignore[arg-type]
    return qs, f2


def _iterate2(
    robot, q: np.ndarray, qm: Any, x0: float, x1: float, tol2: float, max_iter: int, b
) -> tuple[np.ndarray, float, float, float]:
    """The first iterations of :func:`_attempt` on q in place, for robots with
    ``_fast2``: a lane of plain Gauss-Newton steps (lambda = 0, the 2 x 2 closed form
    :func:`_gn2` on Python floats, every step accepted: the common case near a
    solution) with the residual read from its view (``b.errors``), trial points written
    into q itself through ``qm`` (a memoryview of q), the constraint Jacobian of a trial
    point taken only when it is accepted and not yet converged, and trial points expected
    to converge placed by ``forwardKinematics`` alone (as :func:`_attempt` does). It takes
    the decisions of :func:`_attempt`, which goes on from where the lane stops (at the
    first rejected step, a block without the closed form, or the end of the first stall
    window): the same numbers bit for bit (tested).

    Args:
        x0, x1: q[p0], q[p1] (p0, p1: the two passive coordinates), as floats.

    Returns:
        (q, |r|^2 at q, q[p0], q[p1]).
    """
    model, data, cjj, fk, calc, jac, cd, err, p0, p1, z, i0, i1, zrow = b.fast2 or _fast_state(robot, b)
    max_step = _MAX_STEP
    cjj(model, data, q)  # computeJointJacobians also places the joints
    calc(model, data, cd)
    e = err.tolist()
    J = jac(model, data, cd)
    e0, e1, e2 = e
    f2 = e0 * e0 + e1 * e1 + e2 * e2  # |r|^2 exactly as _attempt computes it (_norm2)
    window = f2  # |r|^2 at the start of the current stall window
    lam, nu = 0.0, 2.0
    place_below = _PLACE_ONLY * math.sqrt(tol2)
    lane_end = max_iter if max_iter < _STALL_WINDOW else _STALL_WINDOW
    for it in range(lane_end):
        if f2 <= tol2:
            break
        Jl = J.tolist()
        if Jl[z] != zrow:  # not exactly zero (NaN included): the general loop decides
            break
        r0, r1 = Jl[i0], Jl[i1]
        step = _gn2(r0[p0], r0[p1], r1[p0], r1[p1], e[i0], e[i1])
        if step is None:
            break
        s0, s1, smax2 = step
        if not (-max_step <= s0 <= max_step and -max_step <= s1 <= max_step):  # NaN included
            big = max(abs(s0), abs(s1))
            if big > max_step:
                s0, s1 = s0 * (max_step / big), s1 * (max_step / big)
        qm[p0] = y0 = x0 + s0
        qm[p1] = y1 = x1 + s1
        placed_only = f2 <= place_below
        (fk if placed_only else cjj)(model, data, q)
        calc(model, data, cd)
        en = err.tolist()
        e0, e1, e2 = en
        fn = e0 * e0 + e1 * e1 + e2 * e2
        if fn < f2:  # accepted: lambda stays 0, nu 2
            if fn > tol2:
                if placed_only:  # expected to converge, and did not: the joint Jacobians after all
                    cjj(model, data, q)
                    calc(model, data, cd)
                J = jac(model, data, cd)
            f2, e, x0, x1 = fn, en, y0, y1
        else:  # rejected: as _attempt does, which goes on from the next iteration
            qm[p0], qm[p1] = x0, x1
            lam, nu = 1e-6 * smax2, 4.0
            it += 1
            break
    else:
        it = lane_end
    if f2 <= tol2 or it >= max_iter:
        return q, f2, x0, x1  # q holds the accepted point
    q, f2 = _attempt(robot, q, tol2, max_iter, b, start=(it, lam, nu, window))
    ql = q.tolist()
    return q, f2, ql[p0], ql[p1]


def _norm2(r: np.ndarray) -> float:
    """|r|^2: a sequential sum on Python floats for short residuals (the sum
    :func:`_iterate2` takes, bit for bit), else ``r.dot(r)``."""
    if r.size > 8:
        return float(r.dot(r))
    s = 0.0
    for x in r.tolist():
        s += x * x
    return s


def _solver_state(robot, b, direct: bool | None = None) -> tuple:
    """What :func:`_attempt` reads, per thread (kept in ``b.solver``): the model, data,
    Pinocchio functions, per closure (calc, jacobian, data, residual view or None, row
    slice of r, the rows its Jacobian is written into, the passive columns taken from it
    or None, '6d'), the array the step reads (J, or J_p when ``direct``), and the work
    of :func:`_step`: (direct, a J_p buffer, :class:`pkm.core.constraints.GramWork`).

    ``direct`` (only the passive columns kept, written straight into J_p: one copy per
    closure and step less) where no row is structurally zero, there is no 2 x 2 closed
    form and the passive columns are not contiguous (``direct`` None; False: J kept whole,
    the general layout, which tests compare with)."""
    sh = robot.__dict__.get("_passive_plan") or passive_plan(robot)
    cols = sh.cols
    can = sh.rows is None and not robot._square2 and type(cols) is not slice and sh.n > 0
    direct = can if direct is None else direct and can
    Jpb = np.zeros((sh.m, sh.n))
    gw = GramWork(sh) if sh.gram and sh.n and sh.m else None
    terms = []
    J = Jpb if direct else b.J
    for i, ((cm, sl), cd) in enumerate(zip(robot.constraints._pairs, b.constraint_datas, strict=True)):
        err = b.errors[i] if b.errors is not None else None
        six = robot.constraints.kinds[i] == "6d"
        terms.append((cm.calc, cm.jacobian, cd, err, sl, J[sl], cols if direct else None, six))
    b.solver = st = (
        robot.model,
        b.data,
        pin.computeJointJacobians,
        pin.forwardKinematics,
        tuple(terms),
        J,
        (direct, Jpb, gw),
    )
    return st


def _fill(terms, model, data, exact: bool) -> None:
    """Write each closure's constraint Jacobian (its exact '6d' rows where ``exact``) into
    its rows of the array of :func:`_solver_state` (only the passive columns there when it
    is J_p)."""
    for _, jac, cd, _, _, Jv, cols, six in terms:
        J6 = jac(model, data, cd)
        if J6.ndim == 1:  # eigenpy returns (rows,) when nv = 1
            J6 = J6.reshape(-1, 1)
        if six and exact:
            J6 = jlog6_rows(cd, J6)
        if cols is None:
            Jv[...] = J6
        else:
            J6.take(cols, 1, Jv, "clip")  # indices valid by construction: no bounds buffering


def _attempt(
    robot, q: np.ndarray, tol2: float, max_iter: int, b, start: tuple | None = None
) -> tuple[np.ndarray, float]:
    """One Levenberg-Marquardt run from q; (best q, its squared residual norm). q is
    not modified.

    Each iteration: one step (:func:`_step`), the residual at the trial point, and the
    exact constraint Jacobian only where the trial point is accepted and not yet
    converged. A trial point from a point with |r|^2 <= ``_PLACE_ONLY * tol`` (expected
    to converge) is placed by ``forwardKinematics`` alone, without the joint Jacobians
    (the same placements); they are computed there after all if it is accepted without
    having converged. '6d' rows: the exact derivative of log6(c1Mc2) is
    ``Jlog6(c1Mc2) Ad(c2Mc1) J_c = Jlog6(c2Mc1) J_c`` (one 6 x 6 product per closure),
    used where |r|^2 > ``_EXACT_ABOVE``; closer, Pinocchio's J_c itself (Jlog6 = I + O(|r|)
    is invertible: the same row and null spaces, so the steps stay minimum-norm, and
    the convergence stays quadratic).

    Args:
        start: (iteration, lambda, nu, |r|^2 at the start of the stall window) to go on
            from (:func:`_iterate2` hands over there); None for a fresh attempt.
    """
    model, data, cjj, fk, terms, J, work = b.solver or _solver_state(robot, b)
    euclid = robot.euclidean
    passive = robot.passive_idx_v
    r, rn = b.r, b.r2
    q = q.copy()
    cjj(model, data, q)
    for calc, _, cd, err, sl, _, _, _ in terms:
        calc(model, data, cd)
        r[sl] = cd.constraint_position_error if err is None else err
    f2 = _norm2(r)
    if f2 > tol2:  # else no step: closed at the start (a seed at the solution)
        _fill(terms, model, data, f2 > _EXACT_ABOVE)
    Jp = J if work[0] else None  # J is J_p itself (the damped model's prediction reads it)
    it0, lam, nu, window = (0, 0.0, 2.0, f2) if start is None else start
    place_below = _PLACE_ONLY * math.sqrt(tol2)
    dv = np.zeros(0 if euclid else model.nv)  # used only when not euclid
    # every solve below is tested for finiteness (gram_solve, the decrease of |r|^2): one
    # errstate for the attempt instead of one per step (2 us each)
    with np.errstate(all="ignore"):
        for it in range(it0, max_iter):
            if f2 <= tol2:
                break
            if it % _STALL_WINDOW == 0:
                if it and f2 > (1.0 - _STALL_DECREASE) * window:
                    break  # stalled: |r|^2 decreased by less than 0.1 % over the window
                window = f2
            step, smax2 = _step(robot, J, r, lam, f2, work)
            if smax2 == 0.0:
                break
            if it == 0 and lam == 0.0 and not isinstance(step, list) and max(map(abs, step.tolist())) > _MAX_STEP:
                lam = _LAM_START * smax2  # a first Gauss-Newton step beyond the cap: not trusted, damped
                step, smax2 = _step(robot, J, r, lam, f2, work)
            if isinstance(step, list):  # the 2 x 2 closed form, on Python floats
                big = max(abs(step[0]), abs(step[1]))
                if big > _MAX_STEP:
                    step = [step[0] * (_MAX_STEP / big), step[1] * (_MAX_STEP / big)]
            else:
                big = max(map(abs, step.tolist()))  # |step|_inf (on floats: cheaper than numpy here)
                if big > _MAX_STEP:
                    step *= _MAX_STEP / big
            if not euclid:
                dv[passive] = step
                qn = pin.integrate(model, q, dv)
            else:
                qn = q.copy()
                if type(step) is list:
                    p0, p1 = robot._passive_list
                    qn[p0] += step[0]
                    qn[p1] += step[1]
                else:
                    qn[passive] += step  # nq = nv, q_dot = v: integrate is a sum
            pred = 0.0  # the decrease of |r|^2 the linear model predicts for a damped step
            if lam > 0.0 and type(step) is not list:
                m = (J[:, passive] if Jp is None else Jp).dot(step)
                m += r
                pred = f2 - float(m.dot(m))
            placed_only = f2 <= place_below
            (fk if placed_only else cjj)(model, data, qn)
            for calc, _, cd, err, sl, _, _, _ in terms:
                calc(model, data, cd)
                rn[sl] = cd.constraint_position_error if err is None else err
            fn = _norm2(rn)
            if fn < f2:
                f2_prev = f2
                q, f2, r, rn = qn, fn, rn, r
                if fn > tol2:
                    if placed_only:  # expected to converge, and did not: the joint Jacobians after all
                        cjj(model, data, q)
                        for calc, _, cd, _, _, _, _, _ in terms:
                            calc(model, data, cd)
                    _fill(terms, model, data, fn > _EXACT_ABOVE)
                if not lam > 1e-14 * smax2:
                    lam = 0.0
                elif pred > 0.0:  # Nielsen's update by the gain ratio rho (/3 at rho = 1, kept at rho = 1/2)
                    lam *= max(1.0 / 3.0, 1.0 - (2.0 * (f2_prev - fn) / pred - 1.0) ** 3)
                else:
                    lam /= 3.0
                nu = 2.0
            else:
                lam = max(lam * nu, 1e-6 * smax2)
                nu *= 2.0
                if lam > 1e12 * smax2:
                    break  # stalled: a local minimum of |r|^2
    return q, f2


def solve_closure(
    robot, actuated_values, seed=None, *, base_pose=None, tol: float = 1e-12, max_iter: int = 100, _analyze: bool = True
) -> np.ndarray:
    """Full configuration q closing every loop for the given actuated values.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        actuated_values: Actuated values (m or rad) in ``robot.actuated`` order.
        seed: Full configuration picking the assembly mode; default
            ``robot.default_seed``.
        base_pose: A floating base's pose (``pin.SE3`` or [x, y, z, qx, qy, qz, qw]);
            identity by default; an error for a fixed-base robot.
        tol: Target residual norm (m); results are always within
            :data:`ACCEPT_TOL`.
        max_iter: Iterations per attempt (int in [1, MAX_ITER]); at most
            ``RESTARTS`` more attempts follow a stalled one.

    Returns:
        New array q (nq,). The inputs are not modified.

    Raises:
        JointLimitError: an actuated value outside its limits.
        UnreachableError: the loop does not close (residual stays above
            ACCEPT_TOL), or only with a passive joint beyond its limits.
        PkmError: wrong length, non-finite or complex values, malformed seed,
            base_pose or options.
    """
    return _solve(robot, actuated_values, seed, base_pose=base_pose, tol=tol, max_iter=max_iter, _analyze=_analyze)


def _solve(
    robot,
    actuated_values,
    seed=None,
    *,
    base_pose=None,
    tol: float = 1e-12,
    max_iter: int = 100,
    restarts: int | None = None,
    _analyze: bool = True,
) -> np.ndarray:
    """Closed-loop forward kinematics (globally convergent damped least squares): the
    method ``ClosedLoopRobot.forward`` (this function, bound as the method) and
    :func:`solve_closure`.

    The common case of robots with ``_fast2`` comes first: actuated values as a
    float64 array or a list of floats, the seed a float64 array (nq,) or None, all
    finite, the actuated values within their limits, no base pose, a float tol and an
    int max_iter in range. Its first attempt runs :func:`_iterate2` straight away and
    returns when it closes within the passive limits (none to move by 2 pi) and the
    robot's mobility is known (or not asked for: ``_analyze`` False); otherwise the
    general path checks every input again (and says what is wrong) and goes on from
    that attempt (limits to fit, restarts, the mobility at a first closure).

    Args:
        robot: The robot (``self`` of the method).
        actuated_values: Actuated joint values, m or rad, in ``robot.actuated`` order.
        seed: Full configuration (Pinocchio order) selecting the assembly mode;
            default ``robot.default_seed``.
        base_pose: Pose of a floating base (``pin.SE3`` or [x, y, z, qx, qy, qz, qw], m);
            identity by default. Only for robots with a free-flyer root.
        tol: Residual norm to reach, m (<= 1e-10 is guaranteed).
        max_iter: Iterations per attempt (int >= 1); see :func:`solve_closure`.
        restarts: Random restarts after the attempt from the seed (int >= 0; default
            :data:`RESTARTS`). ``restarts=0`` fails fast where the seed does not close
            (a continuation seeded by a neighbour).
        _analyze: Measure the mobility at the first closure of a robot that did not
            close at load (internal: False while loading).

    Returns:
        The full configuration q (nq,), closures satisfied to ``tol``.

    Raises:
        JointLimitError: an actuated value outside its limits.
        UnreachableError: the loop does not close from the seed.
        PkmError: malformed values, seed, base pose, tol or max_iter.
    """
    if restarts is not None and (type(restarts) is not int or restarts < 0):
        _restarts(restarts)  # raises, before the fast path can return
    first = None
    fast = robot._forward_inputs if base_pose is None else None
    if fast is False:
        fast = _fast_inputs(robot)
    if (
        fast is not None
        and type(tol) is float
        and type(max_iter) is int
        and 0.0 < tol < 1e300
        and 0 < max_iter <= MAX_ITER
    ):
        shape_a, put, inside, finite, shape, l0, h0, l1, h1, p0, p1 = fast
        if type(actuated_values) is np.ndarray:
            al = (
                actuated_values.tolist() if actuated_values.dtype is _F64 and actuated_values.shape == shape_a else None
            )
        elif type(actuated_values) is list and len(actuated_values) == shape_a[0]:
            al = actuated_values if all(type(v) is float for v in actuated_values) else None
        else:
            al = None
        if al is not None and (finite or math.isfinite(sum(al))) and inside(al):
            q = None
            if seed is None:
                q = default_seed(robot, np.array(al))  # a new array, the actuated values set
                ql = q.tolist()
                qm: Any = memoryview(q)  # type: ignore[arg-type]
            elif type(seed) is np.ndarray and seed.dtype is _F64 and seed.shape == shape:
                ql = seed.tolist()
                if math.isfinite(sum(ql)):
                    q = seed.copy()
                    qm = memoryview(q)
                    put(qm, al)
            b = getattr(robot._local, "buffers", None) or robot.buffers()
            if q is not None and b.errors is not None:
                t = tol if tol < ACCEPT_TOL else ACCEPT_TOL
                lane = forward_lane(robot)  # cached on the robot
                if lane is not None and _NATIVE:  # the common case in one C call (pkm.core.native)
                    out = np.empty(lane.nv)
                    if lane.run(lane.plan, q, out, t * t, max_iter, _STALL_WINDOW)[0] == 0 and (
                        not _analyze or robot.mobility_info.closed
                    ):
                        return out
                q, f2, x0, x1 = _iterate2(robot, q, qm, ql[p0], ql[p1], t * t, max_iter, b)
                if (
                    f2 <= _ACCEPT2
                    and l0 <= x0 <= h0
                    and l1 <= x1 <= h1
                    and (not _analyze or robot.mobility_info.closed)
                ):
                    return q
                first = q, f2
    tol2 = _options(tol, max_iter) ** 2
    n_restarts = _restarts(restarts)
    a = robot.check_actuated(actuated_values)
    base = None if base_pose is None and not robot.floating else base_configuration(robot, base_pose)
    q = default_seed(robot, a) if seed is None else robot.check_q(seed)
    q[robot.actuated_idx_q] = a
    if base is not None:
        q[robot.base_idx_q] = base
    return _close(robot, a, q, tol2, max_iter, first, _analyze, n_restarts)


def _restarts(restarts) -> int:
    """The number of random restarts asked (``None``: :data:`RESTARTS`)."""
    if restarts is None:
        return RESTARTS
    if type(restarts) is not int or restarts < 0:
        raise PkmError(f"restarts must be an int >= 0, got {restarts!r}")
    return restarts


def _close(
    robot, a: np.ndarray, q: np.ndarray, tol2: float, max_iter: int, first, _analyze: bool, restarts: int = RESTARTS
) -> np.ndarray:
    """The attempts of :func:`_solve` from a checked seed q (actuated values and base set):
    the first from q (or ``first``, its result when already run), then restarts."""
    if not robot.constraint_models or robot.model.nv == 0:
        return q
    b = getattr(robot._local, "buffers", None) or robot.buffers()
    limits = passive_limits(robot)
    lane = forward_lane(robot)  # cached on the robot
    if lane is not None and _NATIVE and q.dtype == np.float64 and q.flags.c_contiguous and q.shape == (lane.nv,):
        out = np.empty(lane.nv)
    else:
        lane = None
    seed_q = q
    best = math.inf
    violation = None
    ends: list[float] = []
    for attempt in range(restarts + 1):
        if attempt:
            rng = np.random.default_rng(attempt)
            v = np.zeros(robot.model.nv)
            v[robot.passive_idx_v] = rng.normal(0.0, _RESTART_SPREAD[attempt - 1], robot.passive_idx_v.size)
            q = pin.integrate(robot.model, seed_q, v)
            if violation is not None:  # draw the limited passive joints inside their limits
                for i, lo, hi, _, _ in limits:
                    q[i] = rng.uniform(lo, hi)
        if first is not None:  # the first attempt, already run by _solve2 from the same q
            qs, f2 = first
            first = None
        elif (
            attempt == 0 and lane is not None and (lane.run(lane.plan, q, out, tol2, max_iter, _STALL_WINDOW)[0] == 0)
        ):  # the common case in one C call (pkm.core.native): closed within the passive limits
            if _analyze and not robot.mobility_info.closed:
                _first_closure(robot, out)
            return out
        else:
            qs, f2 = (_attempt2 if robot._fast2 and b.errors is not None else _attempt)(robot, q, tol2, max_iter, b)
        best = min(best, f2)
        ends.append(f2)
        if violation is None and len(ends) >= 3 and max(ends[-3:]) - min(ends[-3:]) <= 1e-4 * max(ends[-3:]):
            break  # three attempts from different starts end at the same nonzero least-squares minimum
        if f2 <= ACCEPT_TOL * ACCEPT_TOL:
            qs = qs.copy() if qs is seed_q else qs
            bad = _fit_limits(limits, qs) if limits else None
            if bad is None:
                if _analyze and not robot.mobility_info.closed:
                    _first_closure(robot, qs)
                return qs
            violation = bad
    if violation is not None:
        name, v, lo, hi = violation
        raise UnreachableError(
            f"the loop closes only with passive joint '{name}' at {v:.6g}, outside its limits [{lo:.6g}, {hi:.6g}]"
        )
    raise UnreachableError(
        f"the loop cannot close for {_values_text(robot, a)}: closure residual stays at {math.sqrt(best):.3g} (m, rad)"
    )


_F64 = np.dtype(np.float64)
#: Use the compiled lane (:mod:`pkm.core.native`) where it applies (tests switch it off to
#: compare it with the Python path).
_NATIVE = True


def forward_many(
    robot, actuated, seeds=None, *, base_pose=None, tol: float = 1e-12, max_iter: int = 100, restarts: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`ClosedLoopRobot.forward` for many actuated samples in one call (the batch
    entry point of analyses): the inputs checked once for all, this thread's buffers
    and plans reused, each sample solved by the same solver (the same configurations
    as ``robot.forward``), unreachable samples recorded instead of raised.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        actuated: Actuated values, shape (N, n_actuated), m or rad.
        seeds: None (each sample from ``robot.default_seed``), one configuration (nq,)
            for all samples, or one per sample (N, nq).
        base_pose: A floating base's pose for all samples (see ``robot.forward``).
        tol: Closure tolerance, as ``robot.forward``.
        max_iter: Iteration limit, as ``robot.forward``.
        restarts: Random restarts per sample, as ``robot.forward`` (default
            :data:`RESTARTS`; 0 for samples seeded by a solved neighbour).

    Returns:
        (Q, solved): Q (N, nq) the closed configurations (nan rows where not solved),
        solved (N,) bool, False where the loop does not close (or only beyond a
        passive joint's limits) from that seed.

    Raises:
        JointLimitError: a sample outside the actuated limits (the first; names it).
        PkmError: wrong shapes, non-finite values, bad seeds, base pose or options.
    """
    tol2 = _options(tol, max_iter) ** 2
    n_restarts = _restarts(restarts)
    A = robot._floats(actuated, "actuated values")
    na = len(robot.actuated)
    if A.ndim != 2 or A.shape[1] != na:
        raise PkmError(f"actuated values must have shape (N, {na}), got {A.shape}")
    if not np.isfinite(A).all():
        raise PkmError(f"sample {int(np.argwhere(~np.isfinite(A))[0, 0])} has non-finite actuated values")
    outside = np.flatnonzero(((A < robot.lower - 1e-12) | (A > robot.upper + 1e-12)).any(axis=1))
    if outside.size:
        robot.check_actuated(A[int(outside[0])])  # raises JointLimitError naming the joint
    N, nq = A.shape[0], robot.model.nq
    if seeds is None:
        S = None
    else:
        S = robot._floats(seeds, "seeds")
        if S.shape == (nq,):
            S = np.broadcast_to(S, (N, nq))
        if S.shape != (N, nq):
            raise PkmError(f"seeds must have shape (nq = {nq},) or (N = {N}, nq), got {S.shape}")
        if not np.isfinite(S).all():
            raise PkmError(f"seed {int(np.argwhere(~np.isfinite(S))[0, 0])} has non-finite entries")
    base = None if base_pose is None and not robot.floating else base_configuration(robot, base_pose)
    Q = np.full((N, nq), np.nan)
    solved = np.zeros(N, dtype=bool)
    act_q = robot.actuated_idx_q
    for k in range(N):
        a = A[k]
        try:
            q = default_seed(robot, a) if S is None else S[k].copy()  # a seed function may raise
            q[act_q] = a
            if base is not None:
                q[robot.base_idx_q] = base
            Q[k] = _close(robot, a, q, tol2, max_iter, None, True, n_restarts)
        except UnreachableError:
            continue
        solved[k] = True
    return Q, solved


def _box(lower: list, upper: list):
    """A function telling whether a list of floats lies within [lower, upper] entry
    by entry (False for NaN), unrolled for two and three entries."""
    if len(lower) == 2:
        (l0, l1), (h0, h1) = lower, upper
        return lambda v: l0 <= v[0] <= h0 and l1 <= v[1] <= h1
    if len(lower) == 3:
        (l0, l1, l2), (h0, h1, h2) = lower, upper
        return lambda v: l0 <= v[0] <= h0 and l1 <= v[1] <= h1 and l2 <= v[2] <= h2
    bounds = tuple(zip(lower, upper, strict=True))
    return lambda v: all(lo <= x <= hi for (lo, hi), x in zip(bounds, v, strict=True))


def _put(indices: tuple):
    """A function writing a list of floats into a memoryview at ``indices``, unrolled
    for two and three entries."""
    if len(indices) == 2:
        i0, i1 = indices

        def put2(m: memoryview, v: list) -> None:
            m[i0], m[i1] = v

        return put2
    if len(indices) == 3:
        i0, i1, i2 = indices

        def put3(m: memoryview, v: list) -> None:
            m[i0], m[i1], m[i2] = v

        return put3

    def put(m: memoryview, v: list) -> None:
        for i, x in zip(indices, v, strict=True):
            m[i] = x

    return put


def _fast_inputs(robot) -> tuple | None:
    """Per robot, what the fast path of :func:`_solve` checks inputs against and writes
    them with: (shape of the actuated values, a function writing them into q at their
    indices, whether values lie within the actuated limits (with the 1e-12 margin of
    ``check_actuated``), whether those limits are all finite, the shape of q, the
    limits of q[p0] and q[p1] (with the 1e-9 margin of :func:`_fit_limits`), p0, p1);
    None where it does not apply."""
    cached = robot._forward_inputs
    if cached is not False:
        return cached
    out = None
    p = robot._passive_list
    limits = passive_limits(robot)
    # every q coordinate of these robots is actuated or passive (q = v, no base)
    if robot._fast2 and robot.residual_size == 3 and all(lim[0] in p for lim in limits):
        lo, hi = [-math.inf, -math.inf], [math.inf, math.inf]
        for i, a, c, _, _ in limits:
            lo[p.index(i)], hi[p.index(i)] = a - 1e-9, c + 1e-9
        act_lo = [v - 1e-12 for v in robot._lower_list]
        act_hi = [v + 1e-12 for v in robot._upper_list]
        act = tuple(robot.actuated_idx_q.tolist())
        box = _box(act_lo, act_hi)
        finite = all(math.isfinite(v) for v in act_lo + act_hi)  # then within them means finite
        out = ((len(act),), _put(act), box, finite, robot._shape_q, lo[0], hi[0], lo[1], hi[1], *p)
    robot._forward_inputs = out
    return out


def _values_text(robot, a: np.ndarray, limit: int = 300) -> str:
    text = ", ".join(f"{n}={v:.6g}" for n, v in zip(robot.actuated, a.tolist(), strict=True))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _first_closure(robot, q: np.ndarray) -> None:
    """The mobility of a robot that did not close at load, measured at its first closure."""
    from pkm.core.mobility import analyze, check_actuation

    with robot._lock:
        if robot.mobility_info.closed:
            return
        info = analyze(robot, q)
        check_actuation(robot, info)
        robot.mobility_info = info
