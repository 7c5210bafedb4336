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
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pkm.core.constraints import RANK_RTOL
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
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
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
        self.simple = robot.euclidean and not robot.floating  # q = v coordinates: integrate is a sum
        mask = np.zeros(m.nv, dtype=bool)
        mask[self.all_free] = True
        self.limits = _limits(robot, mask)
        self.actuated_v = set(robot.actuated_idx_v.tolist())
        self._signs_for(self.free)

    def _signs_for(self, free: np.ndarray) -> None:
        """Rows and columns of the determinants of :meth:`signs` for these free coordinates."""
        robot = self.robot
        fl = free.tolist()
        self.sign_rows = np.concatenate([robot.constraint_rows, self.nc + np.arange(self.n)]).astype(int)
        self.sign_pas = np.array([fl.index(i) for i in robot.passive_idx_v.tolist() if i in fl], dtype=int)
        self.square_all = self.sign_rows.size == free.size
        ncr = robot.constraint_rows.size
        self.square_pas = ncr == self.sign_pas.size and ncr > 0
        self.sign_block = np.ix_(self.sign_rows[:ncr], self.sign_pas)

    def hold(self, iv: int) -> None:
        """Hold the coordinate of velocity index iv (a joint at its limit)."""
        self.free = np.array([k for k in self.free.tolist() if k != iv], dtype=int)
        self._signs_for(self.free)

    def release(self) -> None:
        self.free = self.all_free
        self._signs_for(self.free)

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
    if 0 < m <= n:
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
        out.append((jm.idx_q, jm.idx_v, lo, hi, jm.shortname() in _REVOLUTE, m.names[j]))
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
            w = lo + math.fmod(v - lo, _TWO_PI)
            if w < lo:
                w += _TWO_PI
            if w <= hi + 1e-9:
                q[i] = min(w, hi)
                continue
        return entry, v
    return None


def _continue(prob: _Problem, q: np.ndarray, b, tol: float, first=None) -> np.ndarray:
    """From q, the task error taken to zero along its segment (module docstring).

    Raises:
        UnreachableError, SingularityError: no step of the segment works.
    """
    F, G = first if first is not None else prob.evaluate(q, b)
    e0 = F[prob.nc :].copy()
    sig = prob.signs(G)
    done, h = 0.0, 1.0
    start: tuple | None = (F, G)
    Gn = G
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
        if h < _MIN_FRACTION:
            s = np.linalg.svd(G, compute_uv=False)
            ratio = float(s[-1] / s[0]) if s.size and s[0] > 0 else 0.0
            where = f"{100 * done:.3g} % of the way from the seed"
            if ok and len(sig) and prob.signs(Gn) != sig:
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
    return q


def _seed(robot, seed) -> np.ndarray:
    """The seed configuration: ``robot.home`` by default, else a validated copy."""
    if seed is None:
        return robot.home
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


def inverse(robot, target, frame=None, reference=None, rows=None, seed=None, *, tol: float = 1e-12) -> np.ndarray:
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
    task = _invertible(resolve_task(robot, frame, reference, rows))
    tol = _options(tol)
    prob = _problem(robot, task)
    prob.set_target(target)
    return _solve(prob, _seed(robot, seed), tol)


def _solve(prob: _Problem, q0: np.ndarray, tol: float) -> np.ndarray:
    """Solve from q0 (closed first when it is not), holding joints that end beyond their limits."""
    robot = prob.robot
    b = robot.buffers()
    first = prob.evaluate(q0, b)
    if prob.nc and float(np.abs(first[0][: prob.nc]).max()) > ACCEPT_TOL:
        base = robot.base_idx_q
        q0 = robot.forward(robot.actuated_values(q0), seed=q0, base_pose=q0[base] if base.size else None)
        first = prob.evaluate(q0, b)
    q = _continue(prob, q0, b, tol, first)
    bad = _fit(prob.limits, q) if prob.limits else None
    if bad is None:
        return q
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
                q = _continue(prob, q, b, tol)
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
