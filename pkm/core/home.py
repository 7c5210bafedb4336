"""The home configuration of a robot, its default task, and forward kinematics on home's
assembly mode.

**Home** (``robot.home``): a closed configuration, found once per robot (on first use):

1. the sidecar's optional ``home:`` actuator values (m or rad, ``name_mot`` order);
2. else an MJCF ``<keyframe>`` ``<key name="home">`` (its actuated joints' ``qpos``);
3. else the values at which the loader closed the robot (midpoint of finite limits,
   else 0, clipped into the limits),

closed from the robot's seed function when a layer above gave one (the paper's machine:
its analytic working mode), else from the neutral configuration with those values.

**One assembly mode** (:func:`branch_seed`): ``robot.forward(values)`` without a seed
returns the configuration of home's assembly mode. It follows the segment of actuator
values from home's to ``values`` by continuation: Newton steps on the passive joints
that must converge with contraction and keep the sign of the determinant of the passive
closure block (on its rows that are not structurally zero, when that block is square),
the step shortened until they do. When no step length works (the branch ends: a
parallel singularity or the edge of the reachable set on the way) and that block is
square, a closure at ``values`` with home's sign of that determinant (home's assembly
mode, reached around the edge) is searched from a few seeds; without one, forward
kinematics raises :class:`pkm.errors.UnreachableError` naming where the branch ended. A robot with a
seed function (given by the layer above, e.g. the paper's analytic working mode) starts
from that function's answer instead; a robot without a home (it closes nowhere near its
home values) starts from the neutral configuration, as a seed-less solve always did.
``seed=`` chooses the mode explicitly and costs what it always did. Robots with two
passive joints and one '3d' closure (the five-bar, the biglide) run the same continuation
on Python floats (:func:`_follow2`).

**Default task** (:func:`default_task`, ``robot.task``): the frame is the sidecar's
``effector:``, else a frame named ``effector`` (the community's robots), else the last
frame of the longest branch of the tree; the reference is the sidecar's ``reference:``,
else ``"world"``; the rows are the sidecar's ``rows:`` when it declares them, else the
translational rows along which that frame moves at home (``xy`` for a planar robot in
the xy plane, ``xyz`` for a Delta), at most as many as the mechanism's degrees of freedom
that move frames (``robot.mobility`` less its idle motions; a frame whose origin does not
move at home but turns, such as a joint's own frame, gets the rotational rows it turns
about instead, under the same cap): a robot of mobility 1 whose
effector moves in a plane gets the one axis it moves most along at home, one of mobility
2 moving in space the two rows of the largest motion (the largest product of the
singular values of their Jacobian). Without a home the rows are ``xyz``. A default frame
that cannot move relative to its reference (no joint between them:
:func:`moving_joints`) loads with a :class:`pkm.errors.PkmWarning`; inverse kinematics
and analyses refuse such a task (:func:`check_moves`).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from pkm.core.forward import _gn2
from pkm.core.native import forward_lane
from pkm.core.task import Task, parse_axes
from pkm.errors import ClosureSpecError, PkmError, UnreachableError

__all__ = [
    "branch_seed",
    "check_moves",
    "default_frames",
    "default_task",
    "home_configuration",
    "home_values",
    "moving_joints",
    "still_message",
]

_NEWTON_ITER = 12
_MIN_FRACTION = 1.0 / 4096
_CONTRACTION = 0.5
_TOL = 1e-12


def _load_values(robot) -> np.ndarray:
    """The loader's home values: midpoint of finite limits, else 0 clipped into them."""
    lo, hi = robot.lower, robot.upper
    finite = np.isfinite(lo) & np.isfinite(hi)
    mid = 0.5 * (np.where(finite, lo, 0.0) + np.where(finite, hi, 0.0))
    return np.where(finite, mid, np.clip(0.0, lo, hi))


def home_values(robot) -> np.ndarray:
    """The actuator values of home (m or rad): sidecar ``home:``, MJCF keyframe
    ``home``, else the loader's (see the module docstring).

    Raises:
        ClosureSpecError: the sidecar's home values lie outside the actuated joints' limits.
    """
    spec = robot.spec
    if spec is not None and getattr(spec, "home", None) is not None:
        a = np.array(spec.home, dtype=float)
        for n, v, lo, hi in zip(robot.actuated, a.tolist(), robot.lower.tolist(), robot.upper.tolist(), strict=True):
            if not lo - 1e-12 <= v <= hi + 1e-12:
                raise ClosureSpecError(f"{spec.source}: home value {v:.6g} of '{n}' is outside [{lo:.6g}, {hi:.6g}]")
        return a
    return _load_values(robot)  # (an MJCF keyframe 'home' is the spec's home: pkm.core.loader)


def _neutral_seed(robot, a: np.ndarray) -> np.ndarray:
    q = pin.neutral(robot.model)
    q[robot.actuated_idx_q] = a
    return q


def _function_seed(robot, a: np.ndarray) -> np.ndarray | None:
    from pkm.core.hooks import seed_functions

    fns = ((robot.seed_function,) if robot.seed_function is not None else ()) + seed_functions()
    q = next((s for s in (fn(robot, a) for fn in fns) if s is not None), None)
    if q is None:
        return None
    q = np.array(q, dtype=float)
    q[robot.actuated_idx_q] = a
    return q


def home_configuration(robot) -> np.ndarray | None:
    """Home, closed (see the module docstring), or None when it does not close."""
    from pkm.core.forward import solve_closure

    a = home_values(robot)
    seeds = []
    try:
        s = _function_seed(robot, a)
        if s is not None:
            seeds.append(s)
    except PkmError:
        pass
    seeds.append(_neutral_seed(robot, a))
    for s in seeds:
        try:
            return solve_closure(robot, a, seed=s)
        except PkmError:
            continue
    return None  # robot.home says so; forward without a seed starts from the neutral configuration


# -- forward kinematics on home's assembly mode ------------------------------------
def _rows(robot):
    """(rows of the passive block used for the sign, square?)"""
    rows = robot.constraint_rows
    return rows, rows.size == robot.passive_idx_v.size and rows.size > 0


def _sign(J: np.ndarray, robot, rows, square) -> float:
    if not square:
        return 0.0
    if _FAST:
        from pkm.core.inverse import _det_sign_np

        return _det_sign_np(J[np.ix_(rows, robot.passive_idx_v)])
    return float(np.sign(np.linalg.det(J[np.ix_(rows, robot.passive_idx_v)])))


def _evaluate(robot, b, q):
    r, J = b.r, b.J
    robot.constraints.residual_jacobian(robot.model, b.data, b.constraint_datas, q, r, J, exact=True)
    return r, J


def _step(J: np.ndarray, r: np.ndarray, pas) -> np.ndarray:
    from pkm.core.inverse import gauss_newton_step

    return gauss_newton_step(J[:, pas], r)


def _move(robot, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    if robot.euclidean:
        out = q.copy()
        out[robot.passive_idx_v] += dq
        return out
    v = np.zeros(robot.model.nv)
    v[robot.passive_idx_v] = dq
    return pin.integrate(robot.model, q, v)


def _newton(robot, b, q: np.ndarray):
    """(q, converged, J) of Newton's iteration on the passive joints from q, stopped as
    soon as a step is not at most half the previous one (no contraction)."""
    pas = robot.passive_idx_v
    r, J = _evaluate(robot, b, q)
    prev = None
    for _ in range(_NEWTON_ITER):
        if float(r @ r) <= _TOL * _TOL:
            return q, True, J
        dq = _step(J, r, pas)
        n = float(np.linalg.norm(dq))
        if prev is not None and n > _CONTRACTION * prev and n > 1e-9:
            return q, False, J
        prev = n
        q = _move(robot, q, dq)
        r, J = _evaluate(robot, b, q)
    return q, bool(float(r @ r) <= _TOL * _TOL), J


def _values_text(robot, a) -> str:
    return ", ".join(f"{n}={v:.6g}" for n, v in zip(robot.actuated, np.asarray(a).tolist(), strict=True))


def follow(robot, q0: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Continuation of the closed configuration q0 along the segment of actuator values
    from q0's to ``a`` (see the module docstring).

    Raises:
        UnreachableError: the branch of q0 ends before ``a``.
    """
    b = robot.buffers()
    if _FAST and _NATIVE:
        lane = forward_lane(robot)  # cached on the robot
        if lane is not None and q0.dtype == np.float64 and q0.flags.c_contiguous and q0.shape == (lane.nv,):
            trial = q0.copy()
            trial[robot.actuated_idx_q] = a
            out = np.empty(lane.nv)  # the first attempt in one C call (pkm.core.native): else the Python path
            if lane.follow(lane.plan, q0, trial, out, _TOL, _NEWTON_ITER, _CONTRACTION)[0] == 0:
                return out
    if _FAST and robot._fast2 and b.errors is not None:
        return _follow2(robot, b, q0, a)
    a0 = q0[robot.actuated_idx_q].copy()
    rows, square = _rows(robot)
    q = q0.copy()
    _, J = _evaluate(robot, b, q)
    sign = _sign(J, robot, rows, square)
    done, h = 0.0, 1.0
    while done < 1.0:
        h = min(h, 1.0 - done)
        lam = done + h
        trial = q.copy()
        trial[robot.actuated_idx_q] = a0 + lam * (a - a0) if lam < 1.0 else a
        qn, ok, Jn = _newton(robot, b, trial)
        if ok and _sign(Jn, robot, rows, square) == sign:
            q, done = qn, lam
            h *= 2.0
            continue
        h *= 0.25
        if h < _MIN_FRACTION:
            here = a0 + done * (a - a0)
            raise UnreachableError(
                f"the loop cannot close for {_values_text(robot, a)} on home's assembly mode: its branch ends "
                f"near {_values_text(robot, here)} (a parallel singularity or the edge of the reachable set); "
                "pass seed= to choose another mode"
            )
    return q


#: Use the Python-float continuation of :func:`_follow2` where it applies (tests switch
#: it off to compare with the general one).
_FAST = True
#: Use the compiled first attempt (:mod:`pkm.core.native`) where it applies (tests switch
#: it off to compare with the Python path).
_NATIVE = True


def _follow2(robot, b, q0: np.ndarray, a: np.ndarray) -> np.ndarray:
    """:func:`follow` for robots with ``_fast2`` (one '3d' closure, two passive
    coordinates, two rows not structurally zero, q = v): the same continuation, Newton
    iterations and decisions on Python floats, the 2 x 2 passive block solved in closed
    form (where its third row is exactly zero and |det| > 1e-10 |block|_F^2; else the
    general step, :func:`_step`) and its determinant's sign taken from the same numbers."""
    model, data = robot.model, b.data
    cm, cd = robot.constraints.models[0], b.constraint_datas[0]
    calc, jac, cjj, err = cm.calc, cm.jacobian, pin.computeJointJacobians, b.errors[0]
    p0, p1 = robot._passive_list
    (z,) = robot._zero_list
    i0, i1 = robot._row_list
    act = robot._actuated_list if robot.euclidean else robot.actuated_idx_q.tolist()
    pas = robot.passive_idx_v
    tol2 = _TOL * _TOL

    def evaluate(q):
        cjj(model, data, q)
        calc(model, data, cd)
        return err.tolist(), jac(model, data, cd).tolist()

    def sign(Jl) -> float:
        r0, r1 = Jl[i0], Jl[i1]
        d = r0[p0] * r1[p1] - r0[p1] * r1[p0]
        return 1.0 if d > 0 else (-1.0 if d < 0 else 0.0)

    def newton(q):
        e, Jl = evaluate(q)
        prev = None
        for _ in range(_NEWTON_ITER):
            e0, e1, e2 = e
            if e0 * e0 + e1 * e1 + e2 * e2 <= tol2:
                return q, True, Jl
            rz, r0, r1 = Jl[z], Jl[i0], Jl[i1]
            gn = _gn2(r0[p0], r0[p1], r1[p0], r1[p1], e[i0], e[i1]) if rz[p0] == 0.0 and rz[p1] == 0.0 else None
            if gn is not None:  # forward's 2 x 2 Gauss-Newton step (None: |det| <= 1e-10 |block|_F^2)
                s0, s1 = gn[0], gn[1]
                big = max(abs(s0), abs(s1))
                if big > 0.5:  # the cap of gauss_newton_step
                    s0, s1 = s0 * (0.5 / big), s1 * (0.5 / big)
            else:
                s0, s1 = _step(np.array(Jl), np.array(e), pas).tolist()
            n = math.sqrt(s0 * s0 + s1 * s1)
            if prev is not None and n > _CONTRACTION * prev and n > 1e-9:
                return q, False, Jl
            prev = n
            q = q.copy()
            q[p0] += s0
            q[p1] += s1
            e, Jl = evaluate(q)
        e0, e1, e2 = e
        return q, bool(e0 * e0 + e1 * e1 + e2 * e2 <= tol2), Jl

    a0 = [float(v) for v in q0[robot.actuated_idx_q].tolist()]
    al = a.tolist()
    q = q0.copy()
    sg = sign(evaluate(q)[1])
    done, h = 0.0, 1.0
    while done < 1.0:
        h = min(h, 1.0 - done)
        lam = done + h
        trial = q.copy()
        for i, u, v in zip(act, a0, al, strict=True):
            trial[i] = u + lam * (v - u) if lam < 1.0 else v
        qn, ok, Jn = newton(trial)
        if ok and sign(Jn) == sg:
            q, done = qn, lam
            h *= 2.0
            continue
        h *= 0.25
        if h < _MIN_FRACTION:
            here = np.array(a0) + done * (a - np.array(a0))
            raise UnreachableError(
                f"the loop cannot close for {_values_text(robot, a)} on home's assembly mode: its branch ends "
                f"near {_values_text(robot, here)} (a parallel singularity or the edge of the reachable set); "
                "pass seed= to choose another mode"
            )
    return q


def branch_seed(robot, a: np.ndarray) -> np.ndarray:
    """Home continued to ``a`` (closed, home's assembly mode), or the neutral
    configuration for a robot without a home (the last resort of
    :func:`pkm.core.hooks.default_seed`).

    Raises:
        UnreachableError: home's branch does not reach ``a``.
    """
    home = robot._home_or_none()
    if home is None or not robot.constraint_models or robot.passive_idx_v.size == 0:
        return _neutral_seed(robot, a)
    try:
        return follow(robot, home, a)
    except UnreachableError as exc:
        found = _same_mode(robot, home, a)
        if found is None:
            raise exc from None
        return found


#: Perturbations (rad or m, std) of the passive joints of the seeds tried when the
#: segment from home leaves the reachable set (fixed random seeds: reproducible).
_SPREADS = (0.0, 0.0, 0.5, 1.0, 2.0, 3.0, 3.0, 3.0)


def _same_mode(robot, home: np.ndarray, a: np.ndarray) -> np.ndarray | None:
    """When the segment from home leaves the reachable set before ``a``: a closure at
    ``a`` with the sign of home's passive block (its assembly mode), from a few seeds;
    None when none is found or the block is not square (no sign tells the mode)."""
    from pkm.core.forward import solve_closure

    rows, square = _rows(robot)
    if not square:
        return None
    b = robot.buffers()
    _, J = _evaluate(robot, b, home)
    sign = _sign(J, robot, rows, square)
    rng = np.random.default_rng(7)
    for k, spread in enumerate(_SPREADS):
        s = home.copy() if k != 1 else pin.neutral(robot.model)
        s[robot.actuated_idx_q] = a
        if spread:
            v = np.zeros(robot.model.nv)
            v[robot.passive_idx_v] = rng.normal(0.0, spread, robot.passive_idx_v.size)
            s = pin.integrate(robot.model, s, v)
        try:
            q = solve_closure(robot, a, seed=s)
        except PkmError:
            continue
        _, J = _evaluate(robot, b, q)
        if _sign(J, robot, rows, square) == sign:
            return q
    return None


# -- default task ------------------------------------------------------------------
def _deepest_frame(robot) -> str:
    m = robot.model
    if m.njoints <= 1:
        return next((f.name for f in m.frames if f.type == pin.FrameType.BODY), m.frames[0].name)
    depth = [len(m.supports[j]) for j in range(m.njoints)]
    deepest = max(range(1, m.njoints), key=lambda j: (depth[j], -j))
    last = None
    for f in m.frames:
        if f.parentJoint == deepest:
            last = f.name
    return last or m.names[deepest]


def default_frames(robot) -> tuple[str, str]:
    """(frame, reference) of the robot's default task, without its rows (see the module
    docstring); needs no home.

    Raises:
        ClosureSpecError: the sidecar names a frame the model does not have, or the same
            frame as effector and reference.
    """
    spec = robot.spec
    frame = getattr(spec, "effector", None) if spec is not None else None
    reference = getattr(spec, "reference", None) if spec is not None else None
    for key, name in (("effector", frame), ("reference", reference)):
        if name is not None and name != "world" and not robot.model.existFrame(name):
            raise ClosureSpecError(f"{spec.source}: {key} names unknown frame '{name}'")
    if frame is None:
        frame = "effector" if robot.model.existFrame("effector") else _deepest_frame(robot)
    reference = reference or "world"
    if frame == reference and reference != "world":
        raise ClosureSpecError(
            f"{getattr(spec, 'source', robot.source)}: reference names the effector frame '{frame}' (its task "
            "coordinates would always be zero)"
        )
    return frame, reference


def moving_joints(robot, frame: str, reference: str = "world") -> tuple[str, ...]:
    """The joints that move ``frame`` relative to ``reference``: those on the tree's path
    between them (in the support of one frame's joint and not in the other's), a floating
    base's free flyer left out (its pose is an input, never a motion of the mechanism).

    Empty: the frame cannot move relative to the reference (both on one rigid body, such
    as a frame fixed to the base in ``world``), whatever the actuators do.

    Raises:
        PkmError: an unknown frame (named).
    """
    m = robot.model

    def support(name: str) -> set[int]:
        if name == "world":
            return set()
        return set(m.supports[m.frames[robot.frame_id(name)].parentJoint])

    path = (support(frame) ^ support(reference)) - {0}
    if robot.floating:
        path.discard(1)
    return tuple(m.names[j] for j in sorted(path))


def still_message(robot, frame: str, reference: str) -> str | None:
    """Why ``frame`` cannot move relative to ``reference`` (a sentence naming both), or
    None when it can (:func:`moving_joints`); unknown frames, and a frame measured in
    itself, give None (the caller's own checks name them)."""
    if frame == reference:
        return None
    try:
        if moving_joints(robot, frame, reference):
            return None
    except PkmError:
        return None
    return (
        f"frame '{frame}' cannot move relative to '{reference}' in '{robot.name}': no joint lies between them "
        "(both on one rigid body), so its task has no motion and its Jacobian is zero"
    )


#: Not yet looked at (:func:`check_moves`' cache holds None for "moves" and a message for "does not").
_UNKNOWN = object()


def check_moves(robot, frame, reference) -> None:
    """Refuse a task whose frame cannot move relative to its reference (inverse kinematics,
    analyses); the answer is kept per (frame, reference). Frames given as a
    :class:`pkm.core.task.Task`, or None (the robot's default task), are resolved first;
    anything else is left to the caller's own checks.

    Raises:
        PkmError: the frame cannot move relative to the reference (:func:`still_message`).
    """
    try:
        known = robot.__dict__.setdefault("_still", {}).get((frame, reference), _UNKNOWN)
    except TypeError:  # unhashable: the caller names what is wrong
        return
    if known is None:
        return
    if known is _UNKNOWN:
        if isinstance(frame, Task):
            f, r = frame.frame, (frame.reference if reference is None else reference)
        else:
            f, r = frame, reference
        if f is None or r is None:
            d = robot.task
            f, r = (d.frame if f is None else f), (d.reference if r is None else r)
        known = still_message(robot, f, r) if isinstance(f, str) and isinstance(r, str) else None
        if len(robot._still) < 256:
            robot._still[(frame, reference)] = known
    if known is not None:
        raise PkmError(known + "; choose a frame that moves (frame=, or the sidecar's effector:)")


def _motion_rows(J: np.ndarray, moving: tuple[int, ...], k: int) -> tuple[int, ...]:
    """The ``k`` rows of ``moving`` (indices into J's rows) whose motion at home is the
    largest: the subset of J's rows spanning the largest volume (product of its singular
    values; for one row, its norm), ties to the first in x, y, z order."""
    from itertools import combinations

    best, score = moving[:k], -1.0
    for sub in combinations(moving, k):
        s = np.linalg.svd(J[list(sub)], compute_uv=False)
        v = float(np.prod(s))
        if v > score * (1.0 + 1e-9):
            best, score = sub, v
    return best


def default_task(robot) -> Task:
    """The robot's default task (see the module docstring): its frames
    (:func:`default_frames`), the sidecar's ``rows:`` when it declares them, else the
    translational rows along which the frame moves at home, at most as many as the
    mechanism has degrees of freedom that move frames (its mobility less its idle
    motions): with fewer, the rows of the largest motion at home (:func:`_motion_rows`;
    mobility 1: the one axis it moves most along).

    Raises:
        ClosureSpecError: the sidecar names a frame the model does not have.
    """
    frame, reference = default_frames(robot)
    declared = getattr(robot.spec, "rows", None) if robot.spec is not None else None
    if declared is not None:
        return Task(frame, reference, parse_axes(declared))
    axes: tuple[str, ...] = ("x", "y", "z")
    home = robot._home_or_none()
    if home is not None and robot.model.nv:
        try:
            from pkm.core.jacobian import closed_loop_jacobian

            info = robot.mobility_info
            k = max(1, int(info.mobility) - int(info.idle))
            # the translational rows; for a frame whose origin stays put (a joint's own frame
            # on its axis), the rotational ones
            for names in (("x", "y", "z"), ("rx", "ry", "rz")):
                J = closed_loop_jacobian(robot, home, frame, reference, names)
                scale = max(float(np.abs(J).max()), 1e-300)
                moving = tuple(i for i, row in enumerate(J) if np.abs(row).max() > 1e-9 * scale)
                if moving:
                    if len(moving) > k:
                        moving = _motion_rows(J, moving, k)
                    axes = tuple(names[i] for i in moving)
                    break
        except PkmError:
            pass
    return Task(frame, reference, parse_axes(axes))
