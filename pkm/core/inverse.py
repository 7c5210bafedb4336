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


class _Problem:
    """One task on one robot: ids, row indices, the free coordinates; evaluates F and G."""

    def __init__(self, robot, task: Task):
        self.robot, self.task = robot, task
        m = robot.model
        self.fid = robot.frame_id(task.frame)
        self.rid = None if task.reference == "world" else robot.frame_id(task.reference)
        self.lin = [i for i in task.indices if i < 3]
        self.ang = [i - 3 for i in task.indices if i >= 3]
        self.order = list(task.indices)
        self.all_ang = len(self.ang) == 3
        base = set(robot.base_idx_v.tolist())
        self.free = np.array([i for i in range(m.nv) if i not in base], dtype=int)
        self.nc = robot.residual_size
        self.n = len(self.order)
        self.target_R: np.ndarray | None = None
        self.target = np.zeros(self.n)

    # -- task coordinates ------------------------------------------------------------
    def placements(self, data):
        Mf = data.oMf[self.fid]
        if self.rid is None:
            return Mf.translation.copy(), Mf.rotation.copy()
        Mr = data.oMf[self.rid]
        Rt = Mr.rotation.T
        return Rt @ (Mf.translation - Mr.translation), Rt @ Mf.rotation

    def coordinates(self, p: np.ndarray, R: np.ndarray) -> np.ndarray:
        phi = pin.log3(R) if self.ang else np.zeros(3)
        full = np.concatenate([p, phi])
        return full[self.order]

    def set_target(self, target) -> None:
        """Validate a target (numbers in task order, or an SE3 for six rows)."""
        robot = self.robot
        if isinstance(target, pin.SE3):
            if self.n != 6:
                raise PkmError(f"a pin.SE3 target needs a task of all six rows, got rows {self.task.rows}")
            full = np.concatenate([target.translation, pin.log3(target.rotation)])
            t = full[self.order]
            R = target.rotation.copy()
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

    def error(self, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Task error (task order) at placement (p, R); and the matrices mapping the
        relative angular velocity (reference coordinates) to the angular error rates."""
        e = np.empty(self.n)
        phi = None
        Jang = None
        if self.ang:
            if self.all_ang:
                Rerr = self.target_R.T @ R  # type: ignore[union-attr]
                phi = pin.log3(Rerr)
                Jang = pin.Jlog3(Rerr) @ R.T  # d log3(Rt^T R) = Jlog3 (R^T w) dt
            else:
                phi = pin.log3(R)
                Jang = pin.Jlog3(R) @ R.T
        for k, i in enumerate(self.order):
            if i < 3:
                e[k] = p[i] - self.target[k]
            elif self.all_ang:
                e[k] = phi[i - 3]  # type: ignore[index]
            else:
                d = phi[i - 3] - self.target[k]  # type: ignore[index]
                e[k] = (d + math.pi) % _TWO_PI - math.pi
        return e, Jang, phi

    def evaluate(self, q: np.ndarray, b) -> tuple[np.ndarray, np.ndarray]:
        """(F, G) at q: closure residual and task error, and their derivative by the free
        coordinates (velocity space)."""
        robot, m = self.robot, self.robot.model
        data = b.data
        F = np.empty(self.nc + self.n)
        G = np.empty((self.nc + self.n, self.free.size))
        if self.nc:
            r, J = b.r, b.J
            robot.constraints.residual_jacobian(m, data, b.constraint_datas, q, r, J, exact=True)
            F[: self.nc] = r
            G[: self.nc] = J[:, self.free]
        else:
            pin.computeJointJacobians(m, data, q)
        pin.updateFramePlacements(m, data)
        p, R = self.placements(data)
        e, Jang, _ = self.error(p, R)
        F[self.nc :] = e
        Jf = pin.getFrameJacobian(m, data, self.fid, _LWA).reshape(6, m.nv)
        if self.rid is None:
            lin, ang = Jf[:3], Jf[3:]
        else:
            Jr = pin.getFrameJacobian(m, data, self.rid, _LWA).reshape(6, m.nv)
            Mf, Mr = data.oMf[self.fid], data.oMf[self.rid]
            Rt = Mr.rotation.T
            lin = Rt @ (Jf[:3] - Jr[:3] + pin.skew(Mf.translation - Mr.translation) @ Jr[3:])
            ang = Rt @ (Jf[3:] - Jr[3:])
        dang = Jang @ ang if Jang is not None else None
        for k, i in enumerate(self.order):
            G[self.nc + k] = lin[i][self.free] if i < 3 else dang[i - 3][self.free]  # type: ignore[index]
        return F, G

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        robot = self.robot
        if robot.euclidean and not robot.floating:
            out = q.copy()
            out[self.free] += dq
            return out
        v = np.zeros(robot.model.nv)
        v[self.free] = dq
        return pin.integrate(robot.model, q, v)


def _pinv_step(G: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-norm Gauss-Newton step -G^+ F (relative cut) and the singular values."""
    U, s, Vt = np.linalg.svd(G, full_matrices=False)
    if not s.size or s[0] == 0.0:
        return np.zeros(G.shape[1]), s
    k = int(np.sum(s > RANK_RTOL * s[0]))
    return -(Vt[:k].T @ ((U[:, :k].T @ F) / s[:k])), s


def _cap(dq: np.ndarray) -> np.ndarray:
    big = float(np.abs(dq).max()) if dq.size else 0.0
    return dq * (_MAX_STEP / big) if big > _MAX_STEP else dq


class _Signs:
    """Signs of the determinants of the square systems at a configuration: the passive
    closure block (assembly mode) and the whole closure + task system (working mode),
    each on the rows not structurally zero; None where a system is not square."""

    def __init__(self, prob: _Problem):
        robot = prob.robot
        self.rows = np.concatenate([robot.constraint_rows, prob.nc + np.arange(prob.n)]).astype(int)
        free = prob.free.tolist()
        self.passive = np.array([free.index(i) for i in robot.passive_idx_v.tolist() if i in free], dtype=int)
        self.square_all = self.rows.size == prob.free.size
        self.square_pas = robot.constraint_rows.size == self.passive.size and self.passive.size > 0
        self.ncr = robot.constraint_rows.size

    def of(self, G: np.ndarray) -> tuple:
        out = []
        if self.square_pas:
            out.append(np.sign(np.linalg.det(G[np.ix_(self.rows[: self.ncr], self.passive)])))
        if self.square_all:
            out.append(np.sign(np.linalg.det(G[self.rows])))
        return tuple(out)


def _newton(prob: _Problem, q: np.ndarray, scale: np.ndarray, b, tol: float, iters: int):
    """Newton's iteration on F(q) + scale = 0 (scale: the part of the task error not yet
    asked for, on the task rows). (q, converged, contracted, G at q)."""
    F, G = prob.evaluate(q, b)
    F[prob.nc :] -= scale
    first = None
    prev = None
    for _ in range(iters):
        if float(np.abs(F).max()) <= tol:
            return q, True, True, G
        dq, s = _pinv_step(G, F)
        n = float(np.linalg.norm(dq))
        if first is None:
            first = n
        elif prev is not None and n > _CONTRACTION * prev and n > 1e3 * tol:
            return q, False, False, G
        prev = n
        q = prob.integrate(q, _cap(dq))
        F, G = prob.evaluate(q, b)
        F[prob.nc :] -= scale
    return q, bool(float(np.abs(F).max()) <= tol), True, G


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
    for entry in limits:
        i, _, lo, hi, revolute, _ = entry
        v = float(q[i])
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


def _continue(prob: _Problem, q: np.ndarray, b, tol: float) -> np.ndarray:
    """From a closed q, the task error taken to zero along its segment (see the module
    docstring). Raises Unreachable/SingularityError when no step of the segment works."""
    signs = _Signs(prob)
    F, G = prob.evaluate(q, b)
    e0 = F[prob.nc :].copy()
    sig = signs.of(G)
    done, h = 0.0, 1.0
    while done < 1.0:
        h = min(h, 1.0 - done)
        lam = done + h
        qn, ok, contracted, Gn = _newton(prob, q, (1.0 - lam) * e0, b, tol, _NEWTON_ITER)
        if ok and signs.of(Gn) == sig:
            q, done, G = qn, lam, Gn
            h *= 2.0
            continue
        h *= 0.25
        if h < _MIN_FRACTION:
            s = np.linalg.svd(G, compute_uv=False)
            ratio = float(s[-1] / s[0]) if s.size and s[0] > 0 else 0.0
            where = f"{100 * done:.3g} % of the way from the seed"
            if len(sig) and signs.of(Gn) != sig and ok:
                raise SingularityError(
                    "parallel",
                    f"the target is reached only across a singularity from the seed's mode (stopped {where}); "
                    "give a seed on the target's side",
                    distance=ratio,
                )
            raise UnreachableError(
                f"the target {brief(prob.target)} ({prob.task.rows} of {prob.task.frame!r} in "
                f"{prob.task.reference!r}) is not reached from the seed on its mode: stopped {where}, task error "
                f"{float(np.linalg.norm(F[prob.nc :] if done == 0.0 else (1.0 - done) * e0)):.3g}"
            )
    return q


def _seed(robot, seed) -> np.ndarray:
    """A closed seed configuration: ``robot.home`` by default; a given one closed first
    (by forward kinematics from itself) when it is not."""
    if seed is None:
        return robot.home.copy()
    q = robot.check_q(seed)
    r = robot.constraint_residual(q) if robot.residual_size else np.zeros(0)
    if r.size and float(np.linalg.norm(r)) > ACCEPT_TOL:
        base = robot.base_idx_q
        q = robot.forward(robot.actuated_values(q), seed=q, base_pose=q[base] if base.size else None)
    return q


def _options(tol, max_iter):
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (math.isfinite(tol) and tol > 0):
        raise PkmError(f"tol must be a positive number (m, rad), got {brief(tol)}")
    return min(float(tol), ACCEPT_TOL)


def inverse(robot, target, frame=None, reference=None, rows=None, seed=None, *, tol: float = 1e-12) -> np.ndarray:
    """Closed configuration whose task coordinates equal ``target``.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        target: Task coordinates in the task's row order (m for x/y/z, rad for rx/ry/rz:
            see the module docstring), or a ``pin.SE3`` for a task of six rows.
        frame: Effector frame, or a :class:`pkm.core.task.Task`; default ``robot.task``.
        reference: Frame the target is given in (``"world"`` for the world).
        rows: Task rows (``"xy"``, ``"x,y,rz"``, a sequence...).
        seed: A configuration choosing the working and assembly mode (closed first when
            it is not); default ``robot.home``. A floating base keeps the seed's pose.
        tol: Closure residual and task error to reach (each entry, m or rad); at most
            :data:`ACCEPT_TOL` whatever is asked.

    Returns:
        A new configuration q (nq,): every closure residual and task error entry
        <= ``tol``, every joint within its limits.

    Raises:
        PkmError: malformed target, seed, rows, unknown frame.
        UnreachableError: the target is not reached on the seed's mode (outside the
            workspace, beyond joint limits: the joint is named).
        SingularityError: only across a singularity from the seed's mode.
    """
    task = resolve_task(robot, frame, reference, rows)
    tol = _options(tol, None)
    prob = _Problem(robot, task)
    prob.set_target(target)
    q0 = _seed(robot, seed)
    return _solve(prob, q0, tol)


def _solve(prob: _Problem, q0: np.ndarray, tol: float) -> np.ndarray:
    robot = prob.robot
    b = robot.buffers()
    all_free = prob.free.copy()
    mask = np.zeros(robot.model.nv, dtype=bool)
    mask[all_free] = True
    limits = _limits(robot, mask)
    held: list = []
    q = q0
    bad = None
    for _ in range(len(limits) + 1):
        if not held:
            q = _continue(prob, q0, b, tol)
        else:
            try:
                q = _continue(prob, q, b, tol)
            except PkmError:
                break  # no solution with that joint held: the limit is what stops it
        bad = _fit(limits, q)
        if bad is None:
            return q
        entry, v = bad
        i, iv, lo, hi, _, name = entry
        if entry in held or prob.free.size <= 1:
            break
        # hold the joint at the limit it crossed, solve again with the others
        held.append(entry)
        q = q.copy()
        q[i] = min(max(v, lo), hi)
        prob.free = np.array([k for k in prob.free.tolist() if k != iv], dtype=int)
    prob.free = all_free
    assert bad is not None
    i, iv, lo, hi, _, name = bad[0]
    if iv in robot.actuated_idx_v.tolist():
        raise JointLimitError(name, bad[1], lo, hi)
    raise UnreachableError(
        f"the target is reached only with joint '{name}' at {bad[1]:.6g}, outside its limits [{lo:.6g}, {hi:.6g}]"
    )


def task_coordinates(robot, q, frame=None, reference=None, rows=None) -> np.ndarray:
    """Task coordinates of configuration q: what :func:`inverse` inverts (module docstring).

    Returns:
        Array (len(rows),): m for x/y/z, rad (rotation-vector components) for rx/ry/rz.
    """
    task = resolve_task(robot, frame, reference, rows)
    q = robot.check_q(q)
    prob = _Problem(robot, task)
    data = robot.buffers().data
    pin.forwardKinematics(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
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
    task = resolve_task(robot, frame, reference, rows)
    tol = _options(tol, None)
    prob = _Problem(robot, task)
    if isinstance(targets, Sequence) and targets and all(isinstance(t, pin.SE3) for t in targets):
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
