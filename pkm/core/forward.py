"""Closed-loop forward kinematics: Newton iterations on the closure residual.

Generic for any loaded robot: the actuated coordinates are held, the passive
ones are corrected by least-squares (rank-revealing) steps
``dq_p = -J_c,p^+ r`` on the stacked closure residual r with the Pinocchio
constraint Jacobian J_c, until ``|r| <= tol``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from pkm.errors import UnreachableError
from pkm.core import hooks

__all__ = ["ACCEPT_TOL", "default_seed", "solve_closure"]

#: Largest closure residual (m) ever returned by :func:`solve_closure`.
ACCEPT_TOL = 1e-10
_MAX_STEP = 0.5  # rad or m per Newton step on the passive joints


def default_seed(robot, actuated: np.ndarray) -> np.ndarray:
    """Seed for :func:`solve_closure`: the first registered seed function's answer
    (:func:`pkm.core.hooks.register_seed`; the paper's machine registers its working
    mode), else the actuated values in the neutral configuration.

    Raises:
        UnreachableError: from a seed function (e.g. the paper's circles do not meet).
    """
    return hooks.default_seed(robot, actuated)


def _wrap_and_check_passive(robot, q: np.ndarray) -> np.ndarray:
    m = robot.model
    act = set(robot.actuated_idx_q.tolist())
    for j in range(1, m.njoints):
        jm = m.joints[j]
        if jm.nq != 1 or jm.idx_q in act:
            continue
        i = jm.idx_q
        lo, hi = m.lowerPositionLimit[i], m.upperPositionLimit[i]
        if "R" in jm.shortname() and hi - lo >= 2 * math.pi - 1e-9:
            q[i] = lo + math.fmod(q[i] - lo, 2 * math.pi)
            if q[i] < lo:
                q[i] += 2 * math.pi
            q[i] = min(q[i], hi)
        elif q[i] < lo - 1e-9 or q[i] > hi + 1e-9:
            raise UnreachableError(
                f"the loop closes only with passive joint '{m.names[j]}' at {q[i]:.6g}, "
                f"outside its limits [{lo:.6g}, {hi:.6g}]"
            )
    return q


def solve_closure(robot, actuated_values, seed=None, *, tol: float = 1e-12, max_iter: int = 50) -> np.ndarray:
    """Full configuration q closing every loop for the given actuated values.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        actuated_values: Actuated values (m or rad) in ``robot.actuated`` order.
        seed: Full configuration picking the assembly mode; default
            ``robot.default_seed``.
        tol: Target residual norm (m); results are always within
            :data:`ACCEPT_TOL`.
        max_iter: Newton iterations.

    Returns:
        New array q (nq,). The inputs are not modified.

    Raises:
        JointLimitError: an actuated value outside its limits.
        UnreachableError: the loop does not close (residual stays above
            ACCEPT_TOL), or only with a passive joint beyond its limits.
        PkmError: wrong length, non-finite values, malformed seed.
    """
    a = robot.check_actuated(actuated_values)
    q = default_seed(robot, a) if seed is None else robot.check_q(seed)
    q[robot.actuated_idx_q] = a
    if not robot.constraint_models:
        return q
    model, b = robot.model, robot.buffers()
    data, cms, cds = b.data, robot.constraint_models, b.constraint_datas
    rows, passive = robot._row_sel, robot.passive_idx_v
    square2 = len(passive) == 2 and robot.constraint_rows.size == 2
    euclid = robot.euclidean
    dv = np.zeros(model.nv)
    best = math.inf
    stall = 0
    norm = math.inf
    for it in range(max_iter + 1):
        pin.computeJointJacobians(model, data, q)
        Js, rs = [], []
        for cm, cd in zip(cms, cds):
            cm.calc(model, data, cd)
            Js.append(pin.getConstraintJacobian(model, data, cm, cd))
            rs.append(cd.constraint_position_error)
        J = (Js[0] if len(Js) == 1 else np.vstack(Js))[rows]
        r = (rs[0] if len(rs) == 1 else np.concatenate(rs))[rows]
        norm = math.sqrt(float(r @ r))
        if norm <= tol or it == max_iter:
            break
        if norm < best * 0.5:
            best, stall = norm, 0
        else:
            stall += 1
            if stall >= 8:
                break
        Jp = J[:, passive]
        step = None
        if square2:
            j11, j12, j21, j22 = Jp.ravel().tolist()
            det = j11 * j22 - j12 * j21
            if abs(det) > 1e-10 * (j11 * j11 + j12 * j12 + j21 * j21 + j22 * j22):
                r0, r1 = r.tolist()
                step = np.array([(j12 * r1 - j22 * r0) / det, (j21 * r0 - j11 * r1) / det])
        if step is None:  # rank-revealing least squares (non-square or near-singular)
            step = -np.linalg.lstsq(Jp, r, rcond=None)[0]
        big = float(np.abs(step).max()) if step.size else 0.0
        if big > _MAX_STEP:
            step *= _MAX_STEP / big
        if euclid:
            q[passive] += step  # nq = nv, q_dot = v: integrate is a sum
        else:
            dv[:] = 0.0
            dv[passive] = step
            q = pin.integrate(model, q, dv)
    if not norm <= ACCEPT_TOL:
        raise UnreachableError(
            f"the loop cannot close for {', '.join(f'{n}={v:.6g}' for n, v in zip(robot.actuated, a))}: "
            f"closure residual stays at {norm:.3g} m"
        )
    return _wrap_and_check_passive(robot, q)
