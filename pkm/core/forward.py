"""Closed-loop forward kinematics: damped least squares on the stacked closure residual.

Generic for any loaded robot. The actuated coordinates (and a floating base's pose)
are held; the passive ones are moved by Levenberg-Marquardt steps on the full
stacked residual r (every row of every closure, :mod:`pkm.core.constraints`) with
its exact Jacobian J:

    dq_p = -V diag(s / (s^2 + lambda)) U^T r,    J_p = U diag(s) V^T,

so every step lies in the row space of J_p (minimum norm: idle motions stay where
the seed put them). lambda = 0 (Gauss-Newton, singular values below
``RANK_RTOL * s_max`` cut) while the residual norm decreases; on a rejected step
lambda grows (by a factor that doubles at each rejection in a row; divided by 3 at
each accepted step) and the step shrinks towards steepest descent, so the iteration
converges from far away (metres, rotations near pi). Each step is also capped to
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
from pkm.core.constraints import RANK_RTOL
from pkm.errors import PkmError, UnreachableError
from pkm.util.text import brief

__all__ = ["ACCEPT_TOL", "MAX_ITER", "RESTARTS", "default_seed", "solve_closure"]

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
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_TWO_PI = 2.0 * math.pi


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
        found.append((jm.idx_q, lo, hi, jm.shortname() in _REVOLUTE, m.names[j]))
    robot.__dict__["_passive_limits"] = out = tuple(found)
    return out


def _fit_limits(limits, q: np.ndarray):
    """Bring q into the passive limits in place (revolutes by 2 pi k); the first
    violation (name, value, lo, hi) that cannot be fixed, else None."""
    ql = q.tolist()  # Python floats: the same values, cheaper comparisons
    for i, lo, hi, revolute, name in limits:
        v = ql[i]
        if lo - 1e-9 <= v <= hi + 1e-9:
            continue
        if revolute:
            w = lo + math.fmod(v - lo, _TWO_PI)
            if w < lo:
                w += _TWO_PI
            if w <= hi + 1e-9:
                q[i] = min(w, hi)
                continue
            if w - _TWO_PI >= lo - 1e-9:
                q[i] = max(w - _TWO_PI, lo)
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


def _step(robot, J: np.ndarray, r: np.ndarray, lam: float) -> tuple[np.ndarray | list[float], float]:
    """The damped least-squares step on the passive coordinates, and the scale of
    lambda: |J_p|_F^2 (the sum of the squared singular values). The step is a list of two
    floats when the 2 x 2 closed form applies."""
    passive = robot.passive_idx_v
    if lam == 0.0 and robot._square2:
        blk = robot._block2(J.tolist())
        if blk is not None:  # two passive joints, two rows that are not zero here: 2 x 2 closed form
            a, b, c, d, i0, i1 = blk
            det = a * d - b * c
            f2 = a * a + b * b + c * c + d * d
            if abs(det) > 1e-10 * f2:
                r0, r1 = float(r[i0]), float(r[i1])
                return [(b * r1 - d * r0) / det, (c * r0 - a * r1) / det], f2
    Jp = J[:, passive]
    if lam > 0.0:  # (Jp^T Jp + lambda I) dq = -Jp^T r: well conditioned, in the row space of Jp
        G = Jp.T @ Jp
        scale = float(np.trace(G))
        G[np.diag_indices_from(G)] += lam
        return -np.linalg.solve(G, Jp.T @ r), scale
    U, s, Vt = np.linalg.svd(Jp, full_matrices=False)
    if not s.size or s[0] == 0.0:
        return np.zeros(passive.size), 0.0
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
    """The iteration of :func:`_attempt` on q in place, for robots with ``_fast2``: the
    2 x 2 Gauss-Newton step on Python floats, the residual read from its view
    (``b.errors``), trial points written into q itself through ``qm`` (a memoryview of
    q; its accepted passive values put back at the end), and the constraint Jacobian
    of a trial point taken only when the point is accepted and not yet converged.

    The first iterations run in a lane of plain Gauss-Newton steps (lambda = 0, the
    closed form, every step accepted: the common case near a solution), taking the
    same decisions as the general loop after it, which goes on from where the lane
    stops (at the first rejected step, a block without the closed form, or the end of
    the first stall window). Trial points with |r|^2 <= ``_PLACE_ONLY * sqrt(tol2)``
    at the current point (expected to converge under quadratic convergence) are placed
    by ``forwardKinematics`` alone, without the joint Jacobians (the same placements,
    bit for bit); these are computed there after all if such a point is accepted
    without having converged.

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
    f2 = e0 * e0 + e1 * e1 + e2 * e2  # |r|^2 as numpy's r @ r (a sequential sum: 3 rows)
    lam, nu = 0.0, 2.0
    window = f2  # |r|^2 at the start of the current stall window (the general loop sets it at it = 0)
    moved = False  # q holds a rejected trial point
    place_below = _PLACE_ONLY * math.sqrt(tol2)
    lane_end = max_iter if max_iter < _STALL_WINDOW else _STALL_WINDOW
    for it in range(lane_end):  # the Gauss-Newton lane
        if f2 <= tol2:
            break
        Jl = J.tolist()
        if Jl[z] != zrow:  # not exactly zero (NaN included): the general loop decides
            break
        r0, r1 = Jl[i0], Jl[i1]
        a, bb, c, d = r0[p0], r0[p1], r1[p0], r1[p1]
        det = a * d - bb * c
        smax2 = a * a + bb * bb + c * c + d * d
        if not abs(det) > 1e-10 * smax2:
            break
        e0, e1 = e[i0], e[i1]
        s0, s1 = (bb * e1 - d * e0) / det, (c * e0 - a * e1) / det
        if not (-max_step <= s0 <= max_step and -max_step <= s1 <= max_step):  # NaN included
            big = abs(s0)  # max(abs(s0), abs(s1)), NaN included
            if abs(s1) > big:
                big = abs(s1)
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
        else:  # rejected: as the general loop does, then on with it from the next iteration
            moved = True
            lam = 1e-6 * smax2
            nu = 4.0
            it += 1
            break
    else:
        it = lane_end
    if f2 <= tol2:
        return q, f2, x0, x1  # q holds the accepted point: the lane accepts every step it takes
    for k in range(it, max_iter):  # the general loop of _attempt, from iteration it
        if f2 <= tol2:
            break
        if k % _STALL_WINDOW == 0:
            if k and f2 > (1.0 - _STALL_DECREASE) * window:  # k = 0: no window yet (as _attempt)
                break  # stalled: |r|^2 decreased by less than 0.1 % over the window
            window = f2
        closed_form = False
        if lam == 0.0:  # the closed form of _step, with the same checks
            Jl = J.tolist()
            if Jl[z] == zrow:
                r0, r1 = Jl[i0], Jl[i1]
                a, bb, c, d = r0[p0], r0[p1], r1[p0], r1[p1]
                det = a * d - bb * c
                smax2 = a * a + bb * bb + c * c + d * d
                if abs(det) > 1e-10 * smax2:
                    e0, e1 = e[i0], e[i1]
                    s0, s1 = (bb * e1 - d * e0) / det, (c * e0 - a * e1) / det
                    closed_form = True
        if not closed_form:
            step, smax2 = _step(robot, J, np.array(e), lam)
            if smax2 == 0.0:
                break
            s0, s1 = float(step[0]), float(step[1])
        big = abs(s0)
        if abs(s1) > big:
            big = abs(s1)
        if big > max_step:
            s0, s1 = s0 * (max_step / big), s1 * (max_step / big)
        qm[p0] = y0 = x0 + s0
        qm[p1] = y1 = x1 + s1
        cjj(model, data, q)
        calc(model, data, cd)
        en = err.tolist()
        e0, e1, e2 = en
        fn = e0 * e0 + e1 * e1 + e2 * e2
        if fn < f2:
            f2, e, x0, x1, moved = fn, en, y0, y1, False
            if fn > tol2:
                J = jac(model, data, cd)
            lam = lam / 3.0 if lam > 1e-14 * smax2 else 0.0
            nu = 2.0
        else:
            moved = True
            lam = max(lam * nu, 1e-6 * smax2)
            nu *= 2.0
            if lam > 1e12 * smax2:
                break  # stalled: a local minimum of |r|^2
    if moved:
        qm[p0] = x0
        qm[p1] = x1
    return q, f2, x0, x1


def _attempt(robot, q: np.ndarray, tol2: float, max_iter: int, b) -> tuple[np.ndarray, float]:
    """One Levenberg-Marquardt run from q; (best q, its squared residual norm)."""
    model, stack = robot.model, robot.constraints
    data, cds = b.data, b.constraint_datas
    passive = robot.passive_idx_v
    euclid = robot.euclidean
    if robot._square2:
        p0, p1 = passive.tolist()
    r, J, r2, J2 = b.r, b.J, b.r2, b.J2
    stack.residual_jacobian(model, data, cds, q, r, J)
    f2 = float(r @ r)
    lam, nu = 0.0, 2.0
    dv = np.zeros(0 if euclid else model.nv)  # used only when not euclid
    history: list[float] = []
    for it in range(max_iter):
        if f2 <= tol2:
            break
        if it % _STALL_WINDOW == 0:
            if len(history) and f2 > (1.0 - _STALL_DECREASE) * history[-1]:
                break  # stalled: |r|^2 decreased by less than 0.1 % over the window
            history.append(f2)
        step, smax2 = _step(robot, J, r, lam)
        if smax2 == 0.0:
            break
        if isinstance(step, list):  # the 2 x 2 closed form, on Python floats
            big = max(abs(step[0]), abs(step[1]))
            if big > _MAX_STEP:
                step = [step[0] * (_MAX_STEP / big), step[1] * (_MAX_STEP / big)]
        else:
            big = float(np.abs(step).max())
            if big > _MAX_STEP:
                step *= _MAX_STEP / big
        if not euclid:
            dv[passive] = step
            qn = pin.integrate(model, q, dv)
        elif type(step) is list:
            qn = q.copy()
            qn[p0] += step[0]
            qn[p1] += step[1]
        else:
            qn = q.copy()
            qn[passive] += step  # nq = nv, q_dot = v: integrate is a sum
        stack.residual_jacobian(model, data, cds, qn, r2, J2)
        fn = float(r2 @ r2)
        if fn < f2:
            q, f2 = qn, fn
            r, J, r2, J2 = r2, J2, r, J
            lam = lam / 3.0 if lam > 1e-14 * smax2 else 0.0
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
    robot, actuated_values, seed=None, *, base_pose=None, tol: float = 1e-12, max_iter: int = 100, _analyze: bool = True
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
        _analyze: Measure the mobility at the first closure of a robot that did not
            close at load (internal: False while loading).

    Returns:
        The full configuration q (nq,), closures satisfied to ``tol``.

    Raises:
        JointLimitError: an actuated value outside its limits.
        UnreachableError: the loop does not close from the seed.
        PkmError: malformed values, seed, base pose, tol or max_iter.
    """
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
    a = robot.check_actuated(actuated_values)
    base = None if base_pose is None and not robot.floating else base_configuration(robot, base_pose)
    q = default_seed(robot, a) if seed is None else robot.check_q(seed)
    q[robot.actuated_idx_q] = a
    if base is not None:
        q[robot.base_idx_q] = base
    if not robot.constraint_models or robot.model.nv == 0:
        return q
    b = robot.buffers()
    limits = passive_limits(robot)
    seed_q = q
    best = math.inf
    violation = None
    ends: list[float] = []
    for attempt in range(RESTARTS + 1):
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
