"""Follow a tool path with any robot's task frame: closed-loop inverse kinematics along the path.

The path (a :class:`~pkm.planning.toolpath.ToolPath`: G-code or a path description, m)
lies in the x-y plane of the task's reference frame, its zero at ``origin`` (default the
task point at the robot's home configuration); the task's other rows (z of a Delta, rz
of a 3-RRR...) keep their values at home. At every point of a fine grid along the path
(:data:`pkm.planning.planner.NODE_SPACING_M`) the closed configuration comes from the
robot's inverse kinematics (:meth:`pkm.ClosedLoopRobot.inverse_path`: continuation from
the seed, its working and assembly mode kept); the timing is then the fastest within the
programmed feed, the joints' velocity limits of the URDF and the acceleration limit
(:mod:`pkm.planning.feed_profile`, as for the paper's machine: slowed at corners and
where the limits require, from rest to rest). The plan is sampled every ``dt``, each
sample solved again by inverse kinematics (so every sample is on the path to the solver's
tolerance), and checked: the finite-difference rates of every 1-dof joint (actuated, and
passive with a velocity limit) within its URDF velocity limit, the actuators' accelerations
within ``amax``.

Units: m, rad, s; rates in m/s or rad/s, accelerations in m/s^2 or rad/s^2 (per joint kind).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from pkm.errors import PkmError, SingularityError, UnreachableError
from pkm.planning.feed_profile import feed_profile, node_times, s_at
from pkm.planning.limits import DEFAULT_AMAX_M_S2, MAX_SAMPLES, check_limits, finite_differences
from pkm.planning.planner import _nodes, _path_at, _segments, _speeds
from pkm.planning.toolpath import ToolPath, short

__all__ = ["RobotPlan", "joint_velocity_limits", "plan_robot"]

_MARGINS = ((0.97, 0.9), (0.9, 0.7), (0.8, 0.5), (0.6, 0.3))  # (velocity, acceleration) safety factors tried


@dataclass
class RobotPlan:
    """A planned trajectory of a robot following a path with its task frame, rest to rest.

    Attributes:
        t: Times (n,), s, uniform.
        points: Path samples (n, 2) in the reference's x-y plane relative to ``origin``, m.
        targets: Task coordinates (n, rows) the samples were solved for (m, rad).
        q: Closed configurations (n, nq).
        values: Actuated joint values (n, m), m or rad, in the robot's actuator order.
        rates: Their rates (n, m), central differences, m/s or rad/s.
        kappa: Condition number of the task Jacobian per sample.
        joints: Names of the checked joints (actuated first, then the passive 1-dof joints
            with a URDF velocity limit).
        columns: Their coordinates' indices in q.
        summary: See :func:`plan_robot`.
    """

    t: np.ndarray
    points: np.ndarray
    targets: np.ndarray
    q: np.ndarray
    values: np.ndarray
    rates: np.ndarray
    kappa: np.ndarray
    joints: tuple
    columns: np.ndarray
    summary: dict = field(default_factory=dict)


def joint_velocity_limits(robot, names) -> np.ndarray:
    """Velocity limits (m/s or rad/s) of the URDF's joints ``names``.

    Raises:
        PkmError: a joint without a (finite, positive) velocity limit.
    """
    out = []
    for n in names:
        jm = robot.model.joints[robot.model.getJointId(n)]
        v = float(robot.model.velocityLimit[jm.idx_v])
        if not (math.isfinite(v) and v > 0):
            raise PkmError(f"actuated joint '{n}' has no velocity limit in its URDF (<limit velocity>): plan needs one")
        out.append(v)
    return np.array(out)


def _positive(v, name: str, unit: str) -> float:
    ok = isinstance(v, numbers.Real) and not isinstance(v, bool)
    x = float(v) if ok else math.nan
    if not (math.isfinite(x) and x > 0):
        raise PkmError(f"{name} must be a positive finite number in {unit}, got {short(v)}")
    return x


def _amax(amax, m: int) -> np.ndarray:
    if amax is None:
        return np.full(m, DEFAULT_AMAX_M_S2)
    a = np.atleast_1d(np.asarray(amax, dtype=object))
    if a.size == 1:
        a = np.repeat(a, m)
    if a.size != m:
        raise PkmError(f"amax takes one value or one per actuated joint ({m}), got {a.size}")
    return np.array([_positive(x, "amax", "m/s^2 or rad/s^2") for x in a], float)


def _task_rows(robot, frame, reference, rows):
    from pkm.core.inverse import resolve_task

    task = resolve_task(robot, frame, reference, rows)
    if "x" not in task.axes or "y" not in task.axes:
        raise PkmError(
            f"the path lies in the x-y plane of '{task.reference}': the task needs rows x and y, got {task.rows}"
        )
    return task


def _targets(task, base: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Task coordinates of path points p (n, 2): base with x, y moved by p."""
    T = np.repeat(base[None], p.shape[0], axis=0)
    T[:, task.axes.index("x")] += p[:, 0]
    T[:, task.axes.index("y")] += p[:, 1]
    return T


def _solve_path(robot, task, T, seed, what: str, s) -> np.ndarray:
    res = robot.inverse_path(T, task, seed=seed)
    if not res.complete:
        k = int(res.stopped)
        t = T[k]
        raise UnreachableError(
            f"{what} {k} (s = {s[k]:.6g} m, target ({', '.join(f'{v:.6g}' for v in t)}) in rows {task.rows}): "
            f"{res.error}"
        )
    return res.configurations


def plan_robot(
    robot,
    path: ToolPath,
    frame=None,
    reference=None,
    rows=None,
    *,
    origin=None,
    seed=None,
    feed_m_s: float = 0.02,
    rapid_m_s: float | None = None,
    dt: float = 0.05,
    amax=None,
) -> RobotPlan:
    """Follow ``path`` with the robot's task frame within its joint limits (module docstring).

    Args:
        robot: A :class:`pkm.ClosedLoopRobot`.
        path: The tool path (m), in the x-y plane of the task's reference frame.
        frame: The task frame (default ``robot.task``), or a Task (then ``reference``
            and ``rows`` stay None).
        reference: The frame the path is given in (default the task's).
        rows: The task rows (default the task's); they must include x and y.
        origin: Task coordinates (in row order, m and rad) of the path's zero; default
            the task coordinates at the seed.
        seed: Configuration choosing the working and assembly mode (default ``robot.home``).
        feed_m_s: Default feed, m/s (segments may carry their own).
        rapid_m_s: Speed of G0 moves, m/s (default 5 x ``feed_m_s``).
        dt: Sampling period, s.
        amax: Acceleration limit of the actuators, one value or one per actuated joint
            (m/s^2 or rad/s^2); default :data:`pkm.planning.limits.DEFAULT_AMAX_M_S2`.

    Returns:
        The plan. Its ``summary``: robot, frame, reference, rows, joints, samples, dt_s,
        duration_s, nominal_duration_s, feed_m_s, vmax (the URDF's, per joint),
        amax (per actuator), peak_rate and peak_acceleration (per joint, finite
        differences of the samples), path_error_max (largest task error of a sample, m
        or rad), kappa_max, kappa_mean.

    Raises:
        UnreachableError: a point of the path the robot cannot reach on the seed's mode
            (the point and why named), or limits allowing no motion.
        PkmError: bad arguments (rows without x and y, an actuated joint without a URDF
            velocity limit, a plan over the size limits).
    """
    from pkm.core.robot import ClosedLoopRobot

    if not isinstance(robot, ClosedLoopRobot):
        raise PkmError(f"robot must be a robot loaded by pkm.load, got {type(robot).__name__}")
    task = _task_rows(robot, frame, reference, rows)
    feed_m_s = _positive(feed_m_s, "feed_m_s", "m/s")
    dt = _positive(dt, "dt", "s")
    rapid_m_s = 5 * feed_m_s if rapid_m_s is None else _positive(rapid_m_s, "rapid_m_s", "m/s")
    act = tuple(robot.actuated)
    amax_a = _amax(amax, len(act))
    # checked joints: the actuated ones (each needs a velocity limit), then the passive 1-dof
    # joints that have one (a passive joint without a limit is not held to any)
    vel = robot.model.velocityLimit
    names = list(act) + [
        robot.model.names[j]
        for j in range(1, robot.model.njoints)
        if robot.model.joints[j].nq == 1
        and robot.model.names[j] not in act
        and math.isfinite(float(vel[robot.model.joints[j].idx_v]))
        and float(vel[robot.model.joints[j].idx_v]) > 0
    ]
    cols = np.array([robot.model.joints[robot.model.getJointId(n)].idx_q for n in names], dtype=int)
    vmax = joint_velocity_limits(robot, names)
    amax_all = np.concatenate([amax_a, np.full(len(names) - len(act), np.inf)])

    q0 = robot.home if seed is None else robot.check_q(seed)
    base = robot.task_coordinates(q0, task)
    if origin is not None:
        o = robot._floats(origin, "origin").reshape(-1)
        if o.size != len(task.axes) or not np.isfinite(o).all():
            raise PkmError(
                f"origin must give {len(task.axes)} finite task coordinates (rows {task.rows}), got {short(origin)}"
            )
        base = o

    segs = _segments(path)
    speeds = _speeds(segs, feed_m_s, rapid_m_s)
    nominal = float(sum(g.length / v for g, v in zip(segs, speeds, strict=True)))
    if not nominal / dt + 2 <= MAX_SAMPLES:
        raise PkmError(f"the plan would take more than {MAX_SAMPLES} samples at dt = {dt:g} s; raise dt or the feed")
    s, p, cap, corner = _nodes(segs, speeds)
    Tn = _targets(task, base, p)
    qn = _solve_path(robot, task, Tn, q0, "path point", s)
    xn = qn[:, cols]

    last: UnreachableError | None = None
    for fv, fa in _MARGINS:
        x = feed_profile(s, xn, cap, corner, vmax * fv, amax_all * fa, dt)
        tn = node_times(s, x)
        n = math.ceil(tn[-1] / dt - 1e-9) + 1
        if n > MAX_SAMPLES:
            raise PkmError(f"the plan would take {n} samples ({tn[-1]:.4g} s at dt = {dt:g} s); raise dt")
        t = np.arange(n) * dt
        st = s_at(t, s, x, tn)
        pts = _path_at(segs, st)
        T = _targets(task, base, pts)
        q = _solve_path(robot, task, T, qn[0], "plan sample", st)
        try:
            check_limits("plan", t, q[:, cols], vmax, amax_all)
        except UnreachableError as exc:
            last = exc
            continue
        break
    else:
        assert last is not None
        raise UnreachableError(f"{last} (joints in order {', '.join(names)})")
    return _finish(robot, task, names, cols, t, pts, T, q, vmax, amax_a, feed_m_s, nominal)


def _finish(robot, task, names, cols, t, pts, T, q, vmax, amax_a, feed_m_s, nominal) -> RobotPlan:
    from pkm.analysis.conditioning import kappa_of

    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    m = len(robot.actuated)
    values = q[:, robot.actuated_idx_q]
    rates = np.gradient(values, dt, axis=0) if t.size > 2 else np.zeros_like(values)
    v, a = finite_differences(q[:, cols], dt) if t.size > 1 else (np.zeros((1, len(cols))), np.zeros((1, len(cols))))
    err = max(float(np.abs(robot.task_coordinates(qk, task) - Tk).max()) for qk, Tk in zip(q, T, strict=True))
    kap = []
    for qk in q:
        try:
            kap.append(float(kappa_of(task.scale(robot.jacobian(qk, task)))))
        except (PkmError, SingularityError):
            kap.append(math.inf)
    kappa = np.array(kap)
    summary = {
        "robot": robot.name,
        "frame": task.frame,
        "reference": task.reference,
        "rows": task.rows,
        "joints": list(names),
        "actuated": list(robot.actuated),
        "samples": int(t.size),
        "dt_s": dt,
        "duration_s": float(t[-1]),
        "nominal_duration_s": nominal,
        "feed_m_s": feed_m_s,
        "vmax": [float(x) for x in vmax],
        "amax": [float(x) for x in amax_a],
        "peak_rate": [float(x) for x in np.abs(v).max(axis=0)],
        "peak_acceleration": [float(x) for x in np.abs(a[:, :m]).max(axis=0)],
        "path_error_max": err,
        "kappa_max": float(kappa.max()),
        "kappa_mean": float(kappa.mean()),
    }
    return RobotPlan(t, pts, T, q, values, rates, kappa, tuple(names), cols, summary)
