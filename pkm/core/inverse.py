"""Closed-loop inverse kinematics of any robot: a task target -> a closed configuration.

The unknowns are every coordinate of the robot except a floating base's (actuated and
passive alike); the equations are the full stacked closure residual r(q) (every row of
every closure, :mod:`pkm.core.constraints`) and the task error e(q) of the task rows
(:mod:`pkm.core.task`). Both are solved together by Gauss-Newton steps on

    F(q) = [r(q); e(q)],   G(q) = [J_c(q); J_e(q)],   dq = -G^+ F,

the pseudo-inverse cutting singular values <= ``RANK_RTOL * sigma_max``: every step is
the minimum-norm one, so a redundant robot (more coordinates than closure and task
equations fix) moves as little as it can from the seed (redundancy resolved by
minimum norm) and idle motions stay where the seed put them.

**Task coordinates** (:func:`task_coordinates`), in the order of the task's rows:

- ``x``, ``y``, ``z``: the position of ``frame``'s origin in ``reference`` coordinates, m;
- ``rx``, ``ry``, ``rz``: the components of the rotation vector (axis times angle, rad,
  angle in [0, pi]) of the orientation of ``frame`` relative to ``reference``,
  ``log3(R_ref^T R_frame)``. For a planar robot turning about z, ``rz`` is the signed
  angle about z in (-pi, pi]. When the task has all three angular rows, the orientation
  error is ``log3(R_target^T R)`` (no wrap-around anywhere); with one or two angular
  rows, the difference of the components, wrapped into (-pi, pi].

A target of a task with all six rows may also be given as a ``pin.SE3`` (position and
rotation of ``frame`` in ``reference``).

**Modes.** The solution is reached by continuation from the seed (default
``robot.home``): the task error is taken from its value at the seed to zero along a
straight segment (in the error coordinates above), in one step when Newton's iteration
converges with contraction and keeps the signs of the determinants of the square
systems involved (the closure block of the passive joints: the assembly mode; the full
closure + task system: the working mode), else in smaller steps. So the result is the
configuration on the seed's working and assembly mode, as long as the segment does not
cross a singularity or leave the workspace; then :class:`pkm.errors.UnreachableError`
(or :class:`pkm.errors.SingularityError` where the system lost rank) says so.

**Limits.** Revolute joints are moved by 2 pi k into their limits where that puts them
inside; a joint left outside its limits is held at the limit it crossed and the solve
is repeated (a redundant robot finds another solution); when none exists,
:class:`pkm.errors.UnreachableError` names the joint.

:func:`inverse_path` follows a sequence of targets, each solve seeded by the previous
solution, and reports where and why it stopped without discarding what it solved.

**Speed.** Robots with q = v coordinates (no floating base), '3d' closures and a
translational task in the world (the five-bar, the biglide, a Delta, a 3-RRR's xy) take
a fast path (:class:`_Fast`: index plans, one LAPACK LU per step and per determinant;
:class:`_Fast22`: two actuators and two passive joints, the whole iteration on Python
floats by 2 x 2 blocks): the same iteration, steps and decisions as the general path,
the same configurations up to rounding (tests compare them to 1e-12). Where the outcome
is already certain, the fast path stops early with the same decision (:data:`_CERTIFY`):
a Newton iteration whose residual can no longer fall to the tolerance (its steps must
halve, so its later iterates stay within a known distance, where F moves by at most a
Lipschitz bound from the robot's geometry: :mod:`pkm.core.lipschitz`), and a continuation
from a point with no task error (a joint just held at its limit), whose every shorter
attempt would be the same problem. Targets beyond the workspace or the joint limits (the
workspace's cell tests) are settled several times faster so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgetrf as _getrf
from scipy.linalg.lapack import dgetrs as _getrs

from pkm.core.constraints import RANK_RTOL
from pkm.core.forward import wrap_into
from pkm.core.home import check_moves
from pkm.core.joints import REVOLUTE
from pkm.core.lipschitz import residual_bound
from pkm.core.native import build_lane
from pkm.core.task import Task
from pkm.errors import JointLimitError, PkmError, SingularityError, UnreachableError
from pkm.util.text import brief

__all__ = ["ACCEPT_TOL", "PathResult", "inverse", "inverse_path", "resolve_task", "task_coordinates"]

#: Largest closure residual and task error (m, rad) ever returned by :func:`inverse`.
ACCEPT_TOL = 1e-10
_MAX_STEP = 0.5  # rad or m per Newton step and coordinate
_NEWTON_ITER = 12  # Newton iterations per continuation step
_MIN_FRACTION = 1.0 / 4096  # smallest continuation step (fraction of the segment)
_CONTRACTION = 0.5  # a second Newton step larger than this times the first: step rejected
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_TWO_PI = 2.0 * math.pi


def resolve_task(robot, frame=None, reference=None, rows=None) -> Task:
    """The task of a call: the arguments given, the robot's default task for the others.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        frame: A :class:`Task` (then ``reference`` and ``rows`` must be None), a frame
            name, or None (``robot.task.frame``).
        reference: Frame name, ``"world"``, or None (``robot.task.reference``).
        rows: Task rows (any spelling of :func:`pkm.core.task.parse_axes`) or None
            (``robot.task.axes``).

    Raises:
        PkmError: a Task given with other arguments, bad rows, unknown frames.
    """
    try:
        key = (frame, reference, rows if not isinstance(rows, list) else tuple(rows))
        known = robot.__dict__.setdefault("_resolved_tasks", {}).get(key)
    except TypeError:  # unhashable: checked below
        key, known = None, None
    if known is not None:
        return known
    task = _resolve(robot, frame, reference, rows)
    if key is not None and len(robot._resolved_tasks) < 256:
        robot._resolved_tasks[key] = task
    return task


def _resolve(robot, frame, reference, rows) -> Task:
    if isinstance(frame, Task):
        if reference is not None or rows is not None:
            raise PkmError("give either a Task or frame/reference/rows, not both")
        task = frame
    else:
        if frame is None or reference is None or rows is None:
            d = robot.task
            frame = d.frame if frame is None else frame
            reference = d.reference if reference is None else reference
            rows = d.axes if rows is None else rows
        task = Task(frame, reference, rows)
    robot.frame_id(task.frame)  # says which frames there are, if unknown
    if task.reference != "world":
        robot.frame_id(task.reference)
    return task


def _check_se3(M: pin.SE3) -> None:
    """A target placement: finite, its rotation a rotation matrix (orthonormal, det +1, to 1e-9)."""
    p, Rm = M.translation, M.rotation
    if not (np.isfinite(p).all() and np.isfinite(Rm).all()):
        raise PkmError(f"the pin.SE3 target has non-finite entries: translation {brief(p.tolist())}")
    if float(np.abs(Rm.T @ Rm - np.eye(3)).max()) > 1e-9 or float(np.linalg.det(Rm)) <= 0.0:
        raise PkmError(f"the pin.SE3 target's rotation is not a rotation matrix: {brief(Rm.tolist())}")


class _Problem:
    """One task on one robot: ids, row order, the free coordinates, the limits, the
    determinant-sign rows; evaluates F and G. Kept per thread (the robot's buffers)."""

    def __init__(self, robot, task: Task):
        self.robot, self.task = robot, task
        m = robot.model
        self.fid = robot.frame_id(task.frame)
        self.rid = None if task.reference == "world" else robot.frame_id(task.reference)
        self.order = list(task.indices)
        self.ang = [i - 3 for i in self.order if i >= 3]
        self.all_ang = len(self.ang) == 3
        base = set(robot.base_idx_v.tolist())
        self.all_free = np.array([i for i in range(m.nv) if i not in base], dtype=int)
        self.free = self.all_free
        self.nc = robot.residual_size
        self.n = len(self.order)
        self.target_R: np.ndarray | None = None
        self.target = np.zeros(self.n)
        self.target_list = [0.0] * self.n
        self._fast: _Fast | None | bool = False  # built on first use (fast_ops)
        self._native: Any = False  # the compiled lane (pkm.core.native), built on first use
        self.simple = robot.euclidean and not robot.floating  # q = v coordinates: integrate is a sum
        mask = np.zeros(m.nv, dtype=bool)
        mask[self.all_free] = True
        self.limits = _limits(robot, mask)
        self.actuated_v = set(robot.actuated_idx_v.tolist())
        self._signs_for(self.free)

    def _signs_for(self, free: np.ndarray) -> None:
        """Rows and columns of the determinants of :meth:`signs` for these free coordinates
        (kept per set of free coordinates: a held joint's plan is made once)."""
        key = tuple(free.tolist())
        known = self.__dict__.setdefault("_sign_plans", {})
        plan = known.get(key)
        if plan is None:
            robot = self.robot
            fl = list(key)
            rows = np.concatenate([robot.constraint_rows, self.nc + np.arange(self.n)]).astype(int)
            pas = np.array([fl.index(i) for i in robot.passive_idx_v.tolist() if i in fl], dtype=int)
            ncr = robot.constraint_rows.size
            square_pas = ncr == pas.size and ncr > 0
            plan = known[key] = (rows, pas, rows.size == free.size, square_pas, np.ix_(rows[:ncr], pas))
        self.sign_rows, self.sign_pas, self.square_all, self.square_pas, self.sign_block = plan

    def hold(self, iv: int) -> None:
        """Hold the coordinate of velocity index iv (a joint at its limit)."""
        self.free = self.free[self.free != iv]
        self._signs_for(self.free)
        if self._fast:
            self._fast.plan()  # type: ignore[union-attr]

    def release(self) -> None:
        self.free = self.all_free
        self._signs_for(self.free)
        if self._fast:
            self._fast.plan()  # type: ignore[union-attr]

    def fast_ops(self, b):
        """The :class:`_Fast` path of this problem, or None where it does not apply
        (or is switched off: ``_FAST``)."""
        if not _FAST:
            return None
        f = self._fast
        if f is False:
            robot = self.robot
            ok = (
                self.simple
                and not self.ang
                and self.rid is None
                and self.nc > 0
                and robot.model.nv > 1  # eigenpy hands back a (rows,) constraint Jacobian when nv = 1
                and all(k == "3d" for k in robot.constraints.kinds)
                and b.errors is not None
            )
            small = (
                ok
                and robot._fast2
                and self.n == 2
                and robot.actuated_idx_v.size == 2
                and robot.model.nv == 4
                and len(robot._zero_list) == 1
            )
            f = self._fast = (_Fast22 if small else _Fast)(self, b) if ok else None
        return f

    def signs(self, G: np.ndarray) -> tuple:
        """Signs of the determinants of the square systems at G: the passive closure
        block (assembly mode) and the whole closure + task system (working mode), each
        on the rows not structurally zero; left out where a system is not square."""
        out = []
        if self.square_pas:
            out.append(float(np.sign(np.linalg.det(G[self.sign_block]))))
        if self.square_all:
            out.append(float(np.sign(np.linalg.det(G[self.sign_rows]))))
        return tuple(out)

    # -- task coordinates ------------------------------------------------------------
    def placements(self, data):
        """(p, R) of the frame in the reference, from placed joints (updates the frames)."""
        m = self.robot.model
        Mf = pin.updateFramePlacement(m, data, self.fid)
        if self.rid is None:
            return Mf.translation, Mf.rotation
        Mr = pin.updateFramePlacement(m, data, self.rid)
        Rt = Mr.rotation.T
        return Rt @ (Mf.translation - Mr.translation), Rt @ Mf.rotation

    def coordinates(self, p: np.ndarray, R: np.ndarray) -> np.ndarray:
        phi = pin.log3(R) if self.ang else np.zeros(3)
        return np.concatenate([p, phi])[self.order]

    def set_target(self, target) -> None:
        """Validate a target (numbers in task order, or an SE3 for six rows)."""
        robot = self.robot
        if isinstance(target, pin.SE3):
            if self.n != 6:
                raise PkmError(f"a pin.SE3 target needs a task of all six rows, got rows {self.task.rows}")
            _check_se3(target)
            t = np.concatenate([target.translation, pin.log3(target.rotation)])[self.order]
            R = target.rotation.copy()
        elif (
            type(target) is np.ndarray
            and target.dtype == np.float64
            and target.shape == (self.n,)
            and math.isfinite(sum(target.tolist()))
            and not self.all_ang
        ):
            t, R = target.copy(), None
        else:
            t = robot._floats(target, "target").reshape(-1)
            if t.size != self.n:
                raise PkmError(
                    f"target must have {self.n} values (rows {self.task.rows}: m for x/y/z, rad for rx/ry/rz), "
                    f"got {t.size}"
                )
            if not np.isfinite(t).all():
                raise PkmError(f"target has non-finite entries: {brief(t)}")
            R = None
            if self.all_ang:
                phi = np.zeros(3)
                for k, i in enumerate(self.order):
                    if i >= 3:
                        phi[i - 3] = t[k]
                R = pin.exp3(phi)
        self.target, self.target_R = t, R
        self.target_list = t.tolist()

    def error(self, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Task error (task order) at placement (p, R), and the matrix mapping the
        relative angular velocity (reference coordinates) to the angular error rates."""
        if not self.ang:
            return p[self.order] - self.target, None
        if self.all_ang:
            Rerr = self.target_R.T @ R  # type: ignore[union-attr]
            phi = pin.log3(Rerr)
            Jang = pin.Jlog3(Rerr) @ R.T  # d log3(Rt^T R) = Jlog3 (R^T w) dt
            full = np.concatenate([p, phi])[self.order]
            e = full - np.where(np.array(self.order) < 3, self.target, 0.0)
            return e, Jang
        phi = pin.log3(R)
        Jang = pin.Jlog3(R) @ R.T
        e = np.concatenate([p, phi])[self.order] - self.target
        for k, i in enumerate(self.order):
            if i >= 3:
                e[k] = (e[k] + math.pi) % _TWO_PI - math.pi
        return e, Jang

    def evaluate(self, q: np.ndarray, b) -> tuple[np.ndarray, np.ndarray]:
        """(F, G) at q: closure residual and task error, and their derivative by the free
        coordinates (velocity space)."""
        robot, m = self.robot, self.robot.model
        data = b.data
        free = self.free
        if self.nc:
            r, J = b.r, b.J
            robot.constraints.residual_jacobian(m, data, b.constraint_datas, q, r, J, exact=True)
        else:
            pin.computeJointJacobians(m, data, q)
        Mf = pin.updateFramePlacement(m, data, self.fid)
        if self.rid is None:
            p, R = Mf.translation, Mf.rotation
        else:
            Mr = pin.updateFramePlacement(m, data, self.rid)
            Rt = Mr.rotation.T
            p, R = Rt @ (Mf.translation - Mr.translation), Rt @ Mf.rotation
        e, Jang = self.error(p, R)
        Jf = pin.getFrameJacobian(m, data, self.fid, _LWA).reshape(6, m.nv)
        if self.rid is None:
            J6 = Jf
        else:
            Jr = pin.getFrameJacobian(m, data, self.rid, _LWA).reshape(6, m.nv)
            lin = Rt @ (Jf[:3] - Jr[:3] + pin.skew(Mf.translation - Mr.translation) @ Jr[3:])
            J6 = np.vstack([lin, Rt @ (Jf[3:] - Jr[3:])])
        if Jang is not None:
            J6 = np.vstack([J6[:3], Jang @ J6[3:]])
        Gt = J6[self.order][:, free]
        if not self.nc:
            return e, Gt
        return np.concatenate([b.r, e]), np.vstack([b.J[:, free], Gt])

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        if self.simple:
            out = q.copy()
            out[self.free] += dq
            return out
        v = np.zeros(self.robot.model.nv)
        v[self.free] = dq
        return pin.integrate(self.robot.model, q, v)


def gauss_newton_step(G: np.ndarray, F: np.ndarray) -> np.ndarray:
    """The minimum-norm Gauss-Newton step ``-G^+ F``, each entry capped to ``_MAX_STEP``.

    On the rows of G that are not exactly zero, by an LU solve where that system is
    square or wide with full row rank (``dq = -G^T (G G^T)^-1 F`` for a wide one: the
    same minimum-norm step), checked to solve it; else by the SVD with the relative
    cut ``RANK_RTOL`` (a rank-deficient or tall system).
    """
    live = np.abs(G).max(axis=1) > 0.0 if G.size else np.zeros(G.shape[0], dtype=bool)
    Gs, Fs = (G, F) if live.all() else (G[live], F[live])
    m, n = Gs.shape
    dq = None
    if 0 < m <= n and _FAST:  # the same LU solve by LAPACK's getrf / getrs, without numpy.linalg's wrapper
        lu, piv, info = _getrf(Gs if m == n else Gs @ Gs.T)
        if info == 0:
            y, info = _getrs(lu, piv, Fs)
            if info == 0:
                dq = -y if m == n else -(Gs.T @ y)
                res = Gs @ dq
                res += Fs
                if not float(np.abs(res).max()) <= 1e-6 * max(float(np.abs(Fs).max()), 1e-300):
                    dq = None  # NaN included
    elif 0 < m <= n:
        try:
            dq = -np.linalg.solve(Gs, Fs) if m == n else -(Gs.T @ np.linalg.solve(Gs @ Gs.T, Fs))
            if not (
                np.isfinite(dq).all()
                and float(np.abs(Gs @ dq + Fs).max()) <= 1e-6 * max(float(np.abs(Fs).max()), 1e-300)
            ):
                dq = None
        except np.linalg.LinAlgError:
            dq = None
    if dq is None:
        if not m:
            return np.zeros(n)
        U, s, Vt = np.linalg.svd(Gs, full_matrices=False)
        if not s.size or s[0] == 0.0:
            return np.zeros(n)
        k = int(np.sum(s > RANK_RTOL * s[0]))
        dq = -(Vt[:k].T @ ((U[:, :k].T @ Fs) / s[:k]))
    big = float(np.abs(dq).max()) if dq.size else 0.0
    return dq * (_MAX_STEP / big) if big > _MAX_STEP else dq


def _newton(prob: _Problem, q: np.ndarray, scale: np.ndarray, b, tol: float, first=None):
    """Newton's iteration on F(q) - [0; scale] = 0 (scale: the part of the task error
    not yet asked for). Stops, not converged, as soon as a step is not at most half the
    previous one (no contraction). (q, converged, G at q)."""
    F, G = first if first is not None else prob.evaluate(q, b)
    nc = prob.nc
    prev = math.inf
    for _ in range(_NEWTON_ITER):
        if nc:
            F[nc:] -= scale
        else:
            F = F - scale
        if float(np.abs(F).max()) <= tol:
            return q, True, G
        dq = gauss_newton_step(G, F)
        n = float(np.abs(dq).max())
        if n > _CONTRACTION * prev and n > 1e3 * tol:
            return q, False, G
        prev = n
        q = prob.integrate(q, dq)
        F, G = prob.evaluate(q, b)
    if nc:
        F[nc:] -= scale
    else:
        F = F - scale
    return q, bool(float(np.abs(F).max()) <= tol), G


def _limits(robot, free_mask: np.ndarray) -> list:
    """(idx_q, idx_v, lo, hi, revolute, name) of each 1-dof joint with finite limits."""
    m = robot.model
    out = []
    for j in range(1, m.njoints):
        jm = m.joints[j]
        if jm.nq != 1 or jm.nv != 1 or not free_mask[jm.idx_v]:
            continue
        lo, hi = float(m.lowerPositionLimit[jm.idx_q]), float(m.upperPositionLimit[jm.idx_q])
        if lo == hi or not (math.isfinite(lo) and math.isfinite(hi)):
            continue
        out.append((jm.idx_q, jm.idx_v, lo, hi, jm.shortname() in REVOLUTE, m.names[j]))
    return out


def _fit(limits, q: np.ndarray):
    """Revolutes moved by 2 pi k into their limits, in place; the first joint left
    outside (its entry and value), else None."""
    ql = q.tolist()
    for entry in limits:
        i, _, lo, hi, revolute, _ = entry
        v = ql[i]
        if lo - 1e-9 <= v <= hi + 1e-9:
            continue
        if revolute:
            w = wrap_into(v, lo, hi)
            if w is not None:
                q[i] = w
                continue
        return entry, v
    return None


def _continue(
    prob: _Problem, q: np.ndarray, b, tol: float, first=None, min_fraction: float = _MIN_FRACTION
) -> np.ndarray:
    """From q, the task error taken to zero along its segment (module docstring); it gives up
    when the step falls below ``min_fraction`` of the segment, or at once when the task error
    at q is exactly zero (a joint just held at its limit: the closure rows are what is left)
    and the first attempt fails: every shorter step would ask Newton's iteration the same
    problem from the same q (the scale ``(1 - lam) e0`` is zero, bit for bit, for every lam),
    so it would fail the same way, and :func:`_stop` gets the same arguments.

    Raises:
        UnreachableError, SingularityError: no step of the segment works.
    """
    fast = prob.fast_ops(b)
    if fast is not None:
        return _continue_fast(fast, q, tol, first, min_fraction)
    F, G = first if first is not None else prob.evaluate(q, b)
    e0 = F[prob.nc :].copy()
    sig = prob.signs(G)
    done, h = 0.0, 1.0
    start: tuple | None = (F, G)
    Gn = G
    still = _CERTIFY and not e0.any()  # no task error at q: every attempt from q is the same problem
    while done < 1.0:
        h = min(h, 1.0 - done)
        lam = done + h
        qn, ok, Gn = _newton(prob, q, (1.0 - lam) * e0, b, tol, start)
        start = None
        if ok and prob.signs(Gn) == sig:
            q, done, G = qn, lam, Gn
            h *= 2.0
            continue
        h *= 0.25
        if h < min_fraction or still:
            _stop(prob, done, e0, G, ok and len(sig) > 0 and prob.signs(Gn) != sig)
    return q


def _continue_fast(
    fast: _Fast, q: np.ndarray, tol: float, first=None, min_fraction: float = _MIN_FRACTION
) -> np.ndarray:
    """:func:`_continue` on the :class:`_Fast` path (the same steps and decisions)."""
    F, G = first if first is not None else fast.evaluate(q)
    e0 = fast.task_error(F)
    sig = fast.signs(G)
    done, h = 0.0, 1.0
    start: tuple | None = (F, G)
    still = _CERTIFY and not any(e0)  # see _continue
    while done < 1.0:
        h = min(h, 1.0 - done)
        lam = done + h
        qn, ok, Gn = fast.newton(q, fast.scaled(e0, 1.0 - lam), tol, start)
        start = None
        if ok and fast.signs(Gn) == sig:
            q, done, G = qn, lam, Gn
            h *= 2.0
            continue
        h *= 0.25
        if h < min_fraction or still:
            _stop(fast.prob, done, np.array(e0), fast.matrix(G), ok and len(sig) > 0 and fast.signs(Gn) != sig)
    return q


def _stop(prob: _Problem, done: float, e0: np.ndarray, G: np.ndarray, crossed: bool) -> None:
    """Raise what stopped the continuation ``done`` of the way (G: the last accepted system).

    Raises:
        SingularityError: Newton converged, but across a sign change of a mode determinant.
        UnreachableError: otherwise.
    """
    where = f"{100 * done:.3g} % of the way from the seed"
    if crossed:
        s = np.linalg.svd(G, compute_uv=False)
        ratio = float(s[-1] / s[0]) if s.size and s[0] > 0 else 0.0
        raise SingularityError(
            "parallel",
            f"the target is reached only across a singularity from the seed's mode (stopped {where}); "
            "give a seed on the target's side",
            distance=ratio,
        )
    info = prob.robot.mobility_info
    dof = info.mobility - info.idle
    more = (
        f"; the task has {prob.n} rows but the robot {dof} degree(s) of freedom: reachable targets lie "
        "on a lower-dimensional set (choose fewer rows)"
        if prob.n > dof
        else ""
    )
    raise UnreachableError(
        f"the target {brief(prob.target.tolist())} ({prob.task.rows} of {prob.task.frame!r} in "
        f"{prob.task.reference!r}) is not reached from the seed on its mode: stopped {where}, task error "
        f"{float(np.linalg.norm((1.0 - done) * e0)):.3g}{more}"
    )


# -- the fast path -------------------------------------------------------------------
#: Use the fast path where it applies (tests switch it off to compare with the general one).
_FAST = True
#: Use the compiled lane (:mod:`pkm.core.native`) where it applies, within the fast path
#: (tests switch it off to compare it with the Python fast path).
_NATIVE = True
#: Stop early where the outcome is already certain: a Newton iteration of the fast path as
#: soon as it cannot converge any more (:func:`_cannot_converge`), a continuation whose
#: every attempt is the same problem after its first failure (:func:`_continue`). Tests
#: switch it off to compare with the full iterations.
_CERTIFY = True
#: A 2 x 2 block is solved in closed form when |det| > this times its squared Frobenius
#: norm (else the general step decides, with its checks and its SVD).
_BLOCK_RTOL = 1e-6


def _det_sign_np(A: np.ndarray) -> float:
    """Sign of det A by one LAPACK LU factorisation (0.0 when exactly singular)."""
    lu, piv, info = _getrf(A)
    if info != 0:
        return 0.0
    neg = sum(1 for v in lu.diagonal().tolist() if v < 0.0)
    neg += sum(1 for i, p in enumerate(piv.tolist()) if p != i)  # row swaps (getrf's 0-based pivots)
    return -1.0 if neg % 2 else 1.0


def _cannot_converge(bound, q: np.ndarray, rho: float, prev: float, left: int, tol: float) -> bool:
    """True when Newton's iteration at q (largest |F| entry ``rho``, previous step ``prev``,
    ``left`` steps still allowed) can no longer reach |F| <= tol: each accepted step is at
    most half the previous one or at most 1e3 tol (:func:`_newton`'s contraction test), so
    every later iterate lies within ``D = prev + left 1e3 tol`` of q (max norm), where F
    moves by at most ``L D`` (``bound``: :class:`pkm.core.lipschitz.ResidualBound`, L in that
    box); ``rho > tol + L D`` (and a margin for rounding) leaves every later |F| above tol.
    Checked on the bound's floor first (the common, converging case costs one comparison)."""
    reach = prev + left * 1e3 * tol
    if not rho > tol + bound.floor * reach:
        return False
    lip = bound.lipschitz(q, reach)
    return rho > tol + lip * reach * (1.0 + 1e-9) + 1e-9 * (1.0 + lip)


class _Fast:
    """The iteration of the general path (same steps, same decisions, the same numbers
    up to rounding) for a problem whose coordinates are q = v (no floating base), whose
    task rows are translational in the world and whose closures are all '3d': closure
    rows and Jacobians read straight from the constraint datas into a system laid out
    as [closure rows not structurally zero; task rows; the structurally zero rows] by
    precomputed index plans, each step by one LAPACK LU factorisation (``getrf`` /
    ``getrs``, the same LU solve as ``numpy.linalg.solve`` without its wrapper), and the
    determinant signs from one LU each. A system the LU cannot solve accurately (the
    check of :func:`gauss_newton_step`) or whose zero rows are not exactly zero goes
    to :func:`gauss_newton_step` itself."""

    def __init__(self, prob: _Problem, b):
        robot = prob.robot
        self.prob = prob
        m = robot.model
        self.m, self.data = m, b.data
        self.fid = prob.fid
        self.cons = tuple(
            (cm.calc, cm.jacobian, cd, sl)
            for cm, cd, sl in zip(robot.constraints.models, b.constraint_datas, robot.constraints.slices, strict=True)
        )
        self.nc, self.n = prob.nc, prob.n
        rows = robot.constraint_rows
        self.ncl = int(rows.size)
        zero = np.setdiff1d(np.arange(self.nc), rows)
        self.rows, self.zero = rows, zero
        self.rows_all = self.ncl == self.nc
        self.task_rows = np.array(prob.order, dtype=int)
        self.task_sel = slice(0, 3) if prob.order == [0, 1, 2] else self.task_rows
        self.r = np.zeros(self.nc)
        self.J = np.zeros((self.nc, m.nv))
        self.tail = slice(self.ncl, self.ncl + self.n)  # the task rows of F and G
        self.plan()

    def plan(self) -> None:
        """Index plans of the current free coordinates (after a hold or release)."""
        prob = self.prob
        self.free = prob.free
        self.nf = int(prob.free.size)
        self.all_cols = self.nf == self.prob.robot.model.nv
        self.square_pas, self.square_all = prob.square_pas, prob.square_all
        self.live = self.ncl + self.n
        key = tuple(self.free.tolist())
        known = self.__dict__.setdefault("_plans", {})  # per set of free coordinates: made once
        if key not in known:
            bound = residual_bound(prob.robot, self.fid, prob.free)
            known[key] = (np.ix_(np.arange(self.ncl), prob.sign_pas), bound)
        #: Lipschitz bound of F for these free coordinates (:mod:`pkm.core.lipschitz`), or None.
        self.pas_ix, self.bound = known[key]

    def evaluate(self, q: np.ndarray):
        """(F, G) at q, rows laid out as in the class docstring."""
        m, data = self.m, self.data
        pin.computeJointJacobians(m, data, q)
        r, J = self.r, self.J
        for calc, jac, cd, sl in self.cons:
            calc(m, data, cd)
            r[sl] = cd.constraint_position_error
            J[sl] = jac(m, data, cd)
        fid = self.fid
        p = pin.updateFramePlacement(m, data, fid).translation
        Jf = pin.getFrameJacobian(m, data, fid, _LWA)
        F = np.empty(self.nc + self.n)
        G = np.empty((self.nc + self.n, self.nf))
        ncl, tail, ts = self.ncl, self.tail, self.task_sel
        F[tail] = p[ts]
        F[tail] -= self.prob.target
        if self.rows_all:
            F[:ncl] = r
            G[:ncl] = J if self.all_cols else J[:, self.free]
        else:
            F[:ncl] = r[self.rows]
            F[self.live :] = r[self.zero]
            Jc = J if self.all_cols else J[:, self.free]
            G[:ncl] = Jc[self.rows]
            G[self.live :] = Jc[self.zero]
        G[tail] = Jf[ts] if self.all_cols else Jf[ts][:, self.free]
        return F, G

    def step(self, G, F):
        """:func:`gauss_newton_step` of the system (same step)."""
        live = self.live
        if live < G.shape[0] and G[live:].any():
            return gauss_newton_step(G, F)
        Gs, Fs = G[:live], F[:live]
        dq = None
        if 0 < live <= self.nf:
            A = Gs if live == self.nf else Gs @ Gs.T
            lu, piv, info = _getrf(A)
            if info == 0:
                y, info = _getrs(lu, piv, Fs)
                if info == 0:
                    dq = -y if live == self.nf else -(Gs.T @ y)
                    res = Gs @ dq
                    res += Fs
                    if not float(np.abs(res).max()) <= 1e-6 * max(float(np.abs(Fs).max()), 1e-300):
                        dq = None  # NaN included
        if dq is None:
            return gauss_newton_step(G, F)
        big = float(np.abs(dq).max()) if dq.size else 0.0
        return dq * (_MAX_STEP / big) if big > _MAX_STEP else dq

    def signs(self, G) -> tuple:
        """:meth:`_Problem.signs` (the same determinants)."""
        out = []
        if self.square_pas:
            out.append(_det_sign_np(G[self.pas_ix]))
        if self.square_all:
            out.append(_det_sign_np(G[: self.live]))
        return tuple(out)

    def integrate(self, q: np.ndarray, dq) -> np.ndarray:
        if self.all_cols:
            return q + dq
        out = q.copy()
        out[self.free] += dq
        return out

    def maxabs(self, v) -> float:
        return float(np.abs(v).max())

    def newton(self, q: np.ndarray, scale, tol: float, first=None):
        """:func:`_newton` (same iteration and decisions), stopped as soon as it cannot
        converge any more (:func:`_cannot_converge`: the q and G it returns then are not
        those of the full iteration; callers use them only when it converged)."""
        F, G = first if first is not None else self.evaluate(q)
        tail = self.tail
        prev = math.inf
        maxabs = self.maxabs
        bound = self.bound if _CERTIFY else None
        for it in range(_NEWTON_ITER):
            self.shift(F, tail, scale)
            rho = maxabs(F)
            if rho <= tol:
                return q, True, G
            if bound is not None and prev < math.inf and _cannot_converge(bound, q, rho, prev, _NEWTON_ITER - it, tol):
                return q, False, G
            dq = self.step(G, F)
            n = maxabs(dq)
            if n > _CONTRACTION * prev and n > 1e3 * tol:
                return q, False, G
            prev = n
            q = self.integrate(q, dq)
            F, G = self.evaluate(q)
        self.shift(F, tail, scale)
        return q, bool(maxabs(F) <= tol), G

    @staticmethod
    def shift(F, tail, scale) -> None:
        F[tail] -= scale  # F: a new array of evaluate (or the caller's, as in _newton)

    def task_error(self, F):
        return F[self.tail].copy()

    def scaled(self, e0, c: float):
        return c * e0

    def closure_max(self, F) -> float:
        nc, ncl = self.nc, self.ncl
        return max(
            float(np.abs(F[:ncl]).max()) if ncl else 0.0, float(np.abs(F[self.live :]).max()) if nc > ncl else 0.0
        )

    def matrix(self, G) -> np.ndarray:
        return np.asarray(G, dtype=float)


class _Fast22(_Fast):
    """:class:`_Fast` for robots with two actuated and two passive coordinates, one '3d'
    closure whose third row is structurally zero, and two task rows (the five-bar, the
    biglide): the 4 x 4 system [[C_p, C_a], [T_p, T_a]] (closure rows, task rows;
    passive, actuated columns) solved on Python floats by its two 2 x 2 blocks,
    C_p and the Schur complement S = T_a - T_p C_p^-1 C_a (det G = +-det C_p det S:
    the determinant signs come with the step). Where either block has
    |det| <= ``_BLOCK_RTOL`` |block|_F^2, the zero row is not exactly zero, or a joint is
    held, the numbers go to :class:`_Fast` (the general step and determinants)."""

    def __init__(self, prob: _Problem, b):
        super().__init__(prob, b)
        robot = prob.robot
        self.calc, self.jac, self.cd, _ = self.cons[0]
        self.err = b.errors[0]
        self.p0, self.p1 = robot._passive_list
        self.a0, self.a1 = robot._actuated_list
        (self.z,) = robot._zero_list
        self.i0, self.i1 = robot._row_list
        self.t0, self.t1 = prob.order
        cols = [self.p0, self.p1, self.a0, self.a1]
        # det of G (free = every coordinate, in index order) = sign of the column permutation x det [[Cp, Ca], [Tp, Ta]]
        inv = sum(1 for i in range(4) for j in range(i + 1, 4) if cols[i] > cols[j])
        self.perm = -1.0 if inv % 2 else 1.0
        self.zrow = [0.0] * robot.model.nv
        self.ev = self._make_evaluate()
        self._bG: tuple | None = None
        self._bblk: tuple | None = None

    def plan(self) -> None:
        super().plan()
        self.blocks_ok = self.all_cols  # a held joint: the general numbers

    def evaluate(self, q: np.ndarray):
        if not self.blocks_ok:
            return super().evaluate(q)
        return self.ev(q)

    def _make_evaluate(self):
        """evaluate(q) with every name it reads bound as a local (no attribute lookups)."""
        m, data, cd, err, fid, prob = self.m, self.data, self.cd, self.err, self.fid, self.prob
        calc, jac, cjj = self.calc, self.jac, pin.computeJointJacobians
        ufp, gfj, lwa = pin.updateFramePlacement, pin.getFrameJacobian, _LWA
        i0, i1, z, t0, t1 = self.i0, self.i1, self.z, self.t0, self.t1

        def ev(q):
            cjj(m, data, q)
            calc(m, data, cd)
            e = err.tolist()
            p = ufp(m, data, fid).translation.tolist()
            t = prob.target_list
            return [e[i0], e[i1], p[t0] - t[0], p[t1] - t[1], e[z]], (
                jac(m, data, cd).tolist(),
                gfj(m, data, fid, lwa).tolist(),
            )

        return ev

    def solve(self, q0: np.ndarray, tol: float) -> np.ndarray | None:
        """:func:`_solve` in its common case, in one call: q0 closed, the continuation's
        first Newton attempt (the whole segment, scale 0) converging with contraction on
        both blocks' closed forms, the determinant signs of the converged point (its own
        Jacobians) those of q0, every joint inside its limits. The same evaluations, steps
        and decisions as :func:`_solve` in that case (so the same q, bit for bit); None in
        any other case (then :func:`_solve` runs from the start and decides). q0 is not
        modified."""
        if not self.blocks_ok:
            return None
        F, G = self.ev(q0)
        if max(abs(F[0]), abs(F[1]), abs(F[4])) > ACCEPT_TOL:  # closure_max: q0 not closed
            return None
        blk = self._blocks(G)
        if blk is None:
            return None
        up_p, up_s = blk[0] > 0.0, blk[1] > 0.0  # signs(G): (sign det C_p, perm sign det C_p sign det S)
        q, ok, Gn = self.newton(q0, [0.0 * F[2], 0.0 * F[3]], tol, (F, G))  # scaled(task_error(F), 1 - 1)
        if not ok:
            return None
        blk = self._blocks(Gn)
        if blk is None or (blk[0] > 0.0) is not up_p or (blk[1] > 0.0) is not up_s:
            return None
        limits = self.prob.limits
        if limits and _fit(limits, q) is not None:
            return None
        return q

    def newton(self, q: np.ndarray, scale, tol: float, first=None):
        """:func:`_newton` on Python floats (same iteration, steps and decisions); q is
        not modified."""
        if not self.blocks_ok or type(scale) is not list:
            return super().newton(q, scale, tol, first)
        F, G = first if first is not None else self.ev(q)
        s0, s1 = scale
        prev = math.inf
        ev, blocks = self.ev, self._blocks
        p0, p1, a0, a1 = self.p0, self.p1, self.a0, self.a1
        max_step = _MAX_STEP
        q = q.copy()
        qm: Any = memoryview(q)  # type: ignore[arg-type]
        x = q.tolist()
        for _ in range(_NEWTON_ITER):
            F[2] -= s0
            F[3] -= s1
            r0, r1, e0, e1, rz = F
            if abs(r0) <= tol and abs(r1) <= tol and abs(e0) <= tol and abs(e1) <= tol and abs(rz) <= tol:
                return q, True, G
            blk = blocks(G)
            if blk is None:
                dq = _Fast.step(self, self.matrix(G), np.array(F)).tolist()
                d0, d1, d2, d3 = dq
                n = max(abs(d0), abs(d1), abs(d2), abs(d3))
            else:  # the step of _step, inline
                _, ds, (ia, ib, ic, idd), (x00, x01, x10, x11), (s00, s01, s10, s11), (t00, t01, t10, t11) = blk
                y0, y1 = ia * r0 + ib * r1, ic * r0 + idd * r1
                g0, g1 = e0 - (t00 * y0 + t01 * y1), e1 - (t10 * y0 + t11 * y1)
                da0, da1 = -(s11 * g0 - s01 * g1) / ds, -(s00 * g1 - s10 * g0) / ds
                dp0, dp1 = -y0 - (x00 * da0 + x01 * da1), -y1 - (x10 * da0 + x11 * da1)
                n = max(abs(dp0), abs(dp1), abs(da0), abs(da1))
                if not n < math.inf:
                    dq = _Fast.step(self, self.matrix(G), np.array(F)).tolist()
                    d0, d1, d2, d3 = dq
                    n = max(abs(d0), abs(d1), abs(d2), abs(d3))
                else:
                    if n > max_step:
                        c = max_step / n
                        dp0, dp1, da0, da1 = dp0 * c, dp1 * c, da0 * c, da1 * c
                        n = max(abs(dp0), abs(dp1), abs(da0), abs(da1))
                    dq = [0.0] * 4
                    dq[p0], dq[p1], dq[a0], dq[a1] = dp0, dp1, da0, da1
            if n > _CONTRACTION * prev and n > 1e3 * tol:
                return q, False, G
            prev = n
            qm[0] = x[0] = x[0] + dq[0]  # unrolled: the same sums as a loop over the four
            qm[1] = x[1] = x[1] + dq[1]
            qm[2] = x[2] = x[2] + dq[2]
            qm[3] = x[3] = x[3] + dq[3]
            F, G = ev(q)
        F[2] -= s0
        F[3] -= s1
        return q, bool(max(map(abs, F)) <= tol), G

    def matrix(self, G) -> np.ndarray:
        """The system of the general layout of :class:`_Fast` (rows: closure rows, task rows, zero row)."""
        if not isinstance(G, tuple):
            return G
        Jl, Jf = G
        return np.array([Jl[self.i0], Jl[self.i1], Jf[self.t0], Jf[self.t1], Jl[self.z]], dtype=float)

    def _blocks(self, G):
        """(det C_p, det S, C_p^-1 entries, X = C_p^-1 C_a, S, T_p) or None (the general
        numbers decide); kept for the last G (the signs and the step of one point)."""
        if G is self._bG:
            return self._bblk
        blk = self._blocks_of(G)
        self._bG, self._bblk = G, blk
        return blk

    def _blocks_of(self, G):
        Jl, Jf = G
        if Jl[self.z] != self.zrow:
            return None
        p0, p1, a0, a1 = self.p0, self.p1, self.a0, self.a1
        r0, r1, u0, u1 = Jl[self.i0], Jl[self.i1], Jf[self.t0], Jf[self.t1]
        a, bb, c, d = r0[p0], r0[p1], r1[p0], r1[p1]
        dp = a * d - bb * c
        if not abs(dp) > _BLOCK_RTOL * (a * a + bb * bb + c * c + d * d):
            return None
        ia, ib, ic, idd = d / dp, -bb / dp, -c / dp, a / dp
        ca00, ca01, ca10, ca11 = r0[a0], r0[a1], r1[a0], r1[a1]
        x00, x01 = ia * ca00 + ib * ca10, ia * ca01 + ib * ca11
        x10, x11 = ic * ca00 + idd * ca10, ic * ca01 + idd * ca11
        tp00, tp01, tp10, tp11 = u0[p0], u0[p1], u1[p0], u1[p1]
        s00 = u0[a0] - (tp00 * x00 + tp01 * x10)
        s01 = u0[a1] - (tp00 * x01 + tp01 * x11)
        s10 = u1[a0] - (tp10 * x00 + tp11 * x10)
        s11 = u1[a1] - (tp10 * x01 + tp11 * x11)
        ds = s00 * s11 - s01 * s10
        if not abs(ds) > _BLOCK_RTOL * (s00 * s00 + s01 * s01 + s10 * s10 + s11 * s11):
            return None
        return dp, ds, (ia, ib, ic, idd), (x00, x01, x10, x11), (s00, s01, s10, s11), (tp00, tp01, tp10, tp11)

    def step(self, G, F):
        if not isinstance(G, tuple):
            return super().step(G, F)
        return self._step(G, F)

    def _step(self, G, F) -> list:
        blk = self._blocks(G)
        if blk is None:
            return super().step(self.matrix(G), np.array(F)).tolist()
        dp, ds, (ia, ib, ic, idd), (x00, x01, x10, x11), (s00, s01, s10, s11), (tp00, tp01, tp10, tp11) = blk
        r0, r1, e0, e1, _ = F
        y0, y1 = ia * r0 + ib * r1, ic * r0 + idd * r1  # C_p^-1 r
        g0, g1 = e0 - (tp00 * y0 + tp01 * y1), e1 - (tp10 * y0 + tp11 * y1)
        da0, da1 = -(s11 * g0 - s01 * g1) / ds, -(s00 * g1 - s10 * g0) / ds  # S da = -g
        dp0, dp1 = -y0 - (x00 * da0 + x01 * da1), -y1 - (x10 * da0 + x11 * da1)
        dq = [0.0] * 4
        dq[self.p0], dq[self.p1], dq[self.a0], dq[self.a1] = dp0, dp1, da0, da1
        big = max(abs(dp0), abs(dp1), abs(da0), abs(da1))
        if not big < math.inf:
            return super().step(self.matrix(G), np.array(F)).tolist()
        return [v * (_MAX_STEP / big) for v in dq] if big > _MAX_STEP else dq

    def signs(self, G) -> tuple:
        if not isinstance(G, tuple):
            return super().signs(G)
        blk = self._blocks(G)
        if blk is None:
            return super().signs(self.matrix(G))
        dp, ds = blk[0], blk[1]
        sp = 1.0 if dp > 0 else -1.0
        return (sp, self.perm * sp * (1.0 if ds > 0 else -1.0))

    def integrate(self, q: np.ndarray, dq) -> np.ndarray:
        if type(dq) is not list:
            return super().integrate(q, dq)
        return q + np.array(dq)

    def maxabs(self, v) -> float:
        return max(map(abs, v)) if type(v) is list else float(np.abs(v).max())

    @staticmethod
    def shift(F, tail, scale) -> None:
        if type(F) is list:
            F[2] -= scale[0]
            F[3] -= scale[1]
        else:
            F[tail] -= scale

    def task_error(self, F):
        return F[2:4] if type(F) is list else F[self.tail].copy()

    def scaled(self, e0, c: float):
        return [c * e0[0], c * e0[1]] if type(e0) is list else c * e0

    def closure_max(self, F) -> float:
        if type(F) is list:
            return max(abs(F[0]), abs(F[1]), abs(F[4]))
        return super().closure_max(F)


def _seed(robot, seed) -> np.ndarray:
    """The seed configuration: ``robot.home`` by default, else a validated copy."""
    if seed is None:
        return robot.home
    if type(seed) is np.ndarray and seed.dtype == np.float64 and seed.shape == robot._shape_q:
        if math.isfinite(sum(seed.tolist())):
            return seed.copy()
    return robot.check_q(seed)


def _invertible(task: Task) -> Task:
    """The task of an inverse solve: its frame moves relative to its reference.

    Raises:
        PkmError: frame and reference are the same frame (its coordinates are always zero).
    """
    if task.frame == task.reference:
        raise PkmError(
            f"the task frame and its reference are the same frame {task.frame!r}: its coordinates are always "
            "zero; give another reference (e.g. 'world')"
        )
    return task


def _options(tol) -> float:
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (math.isfinite(tol) and tol > 0):
        raise PkmError(f"tol must be a positive number (m, rad), got {brief(tol)}")
    return min(float(tol), ACCEPT_TOL)


def _problem(robot, task: Task) -> _Problem:
    """This thread's problem of a task (kept in the robot's buffers)."""
    b = robot.buffers()
    key = ("inverse", task)
    prob = b.plans.get(key)
    if prob is None:
        prob = b.plans[key] = _Problem(robot, task)
    return prob


def inverse(
    robot,
    target,
    frame=None,
    reference=None,
    rows=None,
    seed=None,
    *,
    tol: float = 1e-12,
    _min_fraction: float = _MIN_FRACTION,
) -> np.ndarray:
    """Closed configuration whose task coordinates equal ``target``.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        target: Task coordinates in the task's row order (m for x/y/z, rad for rx/ry/rz:
            see the module docstring), or a ``pin.SE3`` for a task of six rows.
        frame: Effector frame, or a :class:`pkm.core.task.Task`; default ``robot.task``.
        reference: Frame the target is given in (``"world"`` for the world).
        rows: Task rows (``"xy"``, ``"x,y,rz"``, a sequence...).
        seed: A configuration choosing the working and assembly mode (closed first, by
            forward kinematics from itself, when it is not); default ``robot.home``. A
            floating base keeps the seed's pose.
        tol: Closure residual and task error to reach (each entry, m or rad); at most
            :data:`ACCEPT_TOL` whatever is asked.
        _min_fraction: Internal (callers that only ask whether a target is reached nearby,
            e.g. the workspace's cell tests): the smallest continuation step, a fraction of
            the segment, before giving up; default :data:`_MIN_FRACTION`. A larger one
            gives up sooner where a target cannot be reached on the seed's mode.

    Returns:
        A new configuration q (nq,): every closure residual and task error entry
        <= ``tol``, every joint within its limits.

    Raises:
        PkmError: malformed target, seed, rows, unknown frame.
        JointLimitError: the target needs an actuated joint beyond its limits.
        UnreachableError: the target is not reached on the seed's mode (outside the
            workspace, a passive joint beyond its limits: the joint is named).
        SingularityError: only across a singularity from the seed's mode.
    """
    b = getattr(robot._local, "buffers", None)
    prob = b.plans.get(_DEFAULT) if b is not None and frame is None and reference is None and rows is None else None
    if prob is None:
        task = _invertible(resolve_task(robot, frame, reference, rows))
        check_moves(robot, task.frame, task.reference)  # a frame that cannot move: refused, named
        prob = _problem(robot, task)
        if frame is None and reference is None and rows is None:
            robot.buffers().plans[_DEFAULT] = prob  # the robot's default task: found without hashing a Task
    tol = min(tol, ACCEPT_TOL) if type(tol) is float and 0.0 < tol < math.inf else _options(tol)
    prob.set_target(target)
    plain = (  # a float64 (nq,) seed, every entry finite: the one-call lanes take it as it is
        type(seed) is np.ndarray
        and seed.dtype == np.float64
        and seed.shape == robot._shape_q
        and math.isfinite(sum(seed.tolist()))
    )
    if _NATIVE and _FAST:
        lane = prob._native
        if lane is False:
            lane = prob._native = build_lane(prob, prob.fast_ops(robot.buffers()))
        if lane is not None and tol >= lane.min_tol:  # below: rounding decides (pkm.core.native)
            q0 = robot.home if seed is None else (seed if plain and seed.flags.c_contiguous else None)
            if q0 is not None:  # the common case in one C call (pkm.core.native): else the Python path decides
                out = np.empty(lane.nv)
                code = lane.solve(lane.plan, q0, out, prob.target, tol)[0]
                if code == 0:
                    return out
                if code == 4:  # the continuation's first attempt reached the target: _solve from there
                    bad = _fit(prob.limits, out)
                    return out if bad is None else _held(prob, out, bad, tol, _min_fraction)
    fast = prob._fast
    if _FAST and plain and type(fast) is _Fast22:
        q = fast.solve(seed, tol)  # the common case in one call (the same q as _solve's)
        if q is not None:
            return q
    return _solve(prob, _seed(robot, seed), tol, _min_fraction)


#: Key of the default task's problem in a thread's buffers.
_DEFAULT = ("inverse", "default task")


def _solve(prob: _Problem, q0: np.ndarray, tol: float, min_fraction: float = _MIN_FRACTION) -> np.ndarray:
    """Solve from q0 (closed first when it is not), holding joints that end beyond their limits
    (``min_fraction``: the smallest continuation step, see :func:`_continue`)."""
    robot = prob.robot
    b = robot.buffers()
    fast = prob.fast_ops(b)
    if fast is not None:
        first = fast.evaluate(q0)
        unclosed = fast.closure_max(first[0]) > ACCEPT_TOL
    else:
        first = prob.evaluate(q0, b)
        unclosed = bool(prob.nc) and float(np.abs(first[0][: prob.nc]).max()) > ACCEPT_TOL
    if unclosed:
        base = robot.base_idx_q
        q0 = robot.forward(robot.actuated_values(q0), seed=q0, base_pose=q0[base] if base.size else None)
        first = fast.evaluate(q0) if fast is not None else prob.evaluate(q0, b)
    q = _continue(prob, q0, b, tol, first, min_fraction)
    bad = _fit(prob.limits, q) if prob.limits else None
    if bad is None:
        return q
    return _held(prob, q, bad, tol, min_fraction)


def _held(prob: _Problem, q: np.ndarray, bad: tuple, tol: float, min_fraction: float) -> np.ndarray:
    """:func:`_solve` after its continuation reached the target at q with a joint beyond its
    limits (``bad``: :func:`_fit`'s answer at q): that joint held at the limit it crossed and
    the solve repeated with the others, until every joint fits or no solution is left.

    Raises:
        JointLimitError: an actuated joint is what stops it (named, with its value at q).
        UnreachableError: a passive joint is.
    """
    b = prob.robot.buffers()
    held: list = []
    try:
        while bad is not None:
            entry, v = bad
            i, iv, lo, hi, _, _ = entry
            if entry in held or prob.free.size <= 1:
                break
            held.append(entry)  # hold the joint at the limit it crossed, solve again with the others
            q = q.copy()
            q[i] = min(max(v, lo), hi)
            prob.hold(iv)
            try:
                q = _continue(prob, q, b, tol, None, min_fraction)
            except PkmError:
                break  # no solution with that joint held: the limit is what stops it
            nxt = _fit(prob.limits, q)
            if nxt is None:
                return q
            bad = nxt
    finally:
        prob.release()
    assert bad is not None  # the loop leaves only by return or with a joint outside its limits
    (i, iv, lo, hi, _, name), v = bad
    if iv in prob.actuated_v:
        raise JointLimitError(name, v, lo, hi)
    raise UnreachableError(
        f"the target is reached only with joint '{name}' at {v:.6g}, outside its limits [{lo:.6g}, {hi:.6g}]"
    )


def task_coordinates(robot, q, frame=None, reference=None, rows=None) -> np.ndarray:
    """Task coordinates of configuration q: what :func:`inverse` inverts (module docstring).

    Returns:
        Array (len(rows),): m for x/y/z, rad (rotation-vector components) for rx/ry/rz.
    """
    task = resolve_task(robot, frame, reference, rows)
    q = robot.check_q(q)
    prob = _problem(robot, task)
    data = robot.buffers().data
    pin.forwardKinematics(robot.model, data, q)
    p, R = prob.placements(data)
    return prob.coordinates(p, R)


@dataclass(frozen=True)
class PathResult:
    """What :func:`inverse_path` solved.

    Attributes:
        configurations: Closed configurations (k, nq) of the first k targets.
        stopped: Index of the first target not solved, or None when all were.
        reason: Why it stopped there (the error's message), or None.
        error: The exception raised at ``stopped`` (UnreachableError, SingularityError,
            JointLimitError, PkmError), or None.
    """

    configurations: np.ndarray
    stopped: int | None = None
    reason: str | None = None
    error: Exception | None = None

    @property
    def complete(self) -> bool:
        """True when every target was solved."""
        return self.stopped is None


def inverse_path(robot, targets, frame=None, reference=None, rows=None, seed=None, *, tol: float = 1e-12) -> PathResult:
    """Follow a sequence of targets by continuation: each solve seeded by the previous.

    Args:
        targets: Targets (N, len(rows)) in task order (see :func:`inverse`), or a
            sequence of ``pin.SE3`` for six rows.
        seed: The configuration the first solve starts from (default ``robot.home``).

    Returns:
        A :class:`PathResult`: the configurations of the targets solved before the
        first that was not, and where and why it stopped. Nothing already solved is lost.

    Raises:
        PkmError: a malformed task, seed or target array (before anything is solved).
    """
    task = _invertible(resolve_task(robot, frame, reference, rows))
    check_moves(robot, task.frame, task.reference)
    tol = _options(tol)
    prob = _problem(robot, task)
    if isinstance(targets, Sequence) and targets and all(isinstance(t, pin.SE3) for t in targets):
        if prob.n != 6:
            raise PkmError(f"pin.SE3 targets need a task of all six rows, got rows {task.rows}")
        for k, M in enumerate(targets):
            try:
                _check_se3(M)
            except PkmError as exc:
                raise PkmError(f"target {k}: {exc}") from None
        items: list = list(targets)
    else:
        T = robot._floats(targets, "targets")
        if T.ndim == 1 and prob.n == 1:
            T = T[:, None]
        if T.ndim != 2 or T.shape[1] != prob.n:
            raise PkmError(f"targets must have shape (N, {prob.n}) for rows {task.rows}, got {T.shape}")
        if not np.isfinite(T).all():
            raise PkmError(f"target {int(np.argwhere(~np.isfinite(T))[0, 0])} has non-finite entries")
        items = list(T)
    q = _seed(robot, seed)
    out: list[np.ndarray] = []
    for k, t in enumerate(items):
        try:
            prob.set_target(t)
            q = _solve(prob, q, tol)
        except PkmError as exc:
            conf = np.array(out).reshape(len(out), robot.model.nq)
            return PathResult(conf, k, f"target {k}: {exc}", exc)
        out.append(q)
    return PathResult(np.array(out).reshape(len(out), robot.model.nq))
