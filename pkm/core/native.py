"""The compiled lanes of closed-loop kinematics (the C module ``pkm.core._native``).

A warm solve of :mod:`pkm.core.inverse` or :mod:`pkm.core.forward` spends most of its time
in the Python glue around microsecond Pinocchio calls. For robots of revolute and
prismatic joints and '3d' closures this module hands the common case of three solves to
one C call each, with the checks and decisions of the Python path; anything else is
handed back, and the Python path decides from the start:

- :class:`NativeLane` (inverse kinematics, a square closure + task system with a
  translational task in the world: the five-bar, the biglide, the Delta): the first
  attempt of the continuation (Newton from the seed over the whole segment; seed closed,
  contraction, the mode determinants' signs, the limits);
- :class:`ForwardLane` (a square passive block; with '6d' closures, square or wide):
  forward kinematics' plain Gauss-Newton steps while |r|^2 decreases, and (without '6d'
  closures) the first attempt of :func:`pkm.core.home.follow`.

The kinematics of the C lanes are their own (forward kinematics of the joint tree, the
'3d' residual ``R1^T (p2 - p1)`` and its exact derivative, the '6d' residual
``log6(c1Mc2)`` (Pinocchio 4.1's FrameAnchorConstraintModel, log3/log6 as Pinocchio
computes them), its constraint Jacobian and ``Jlog6`` times it, the task point and its
Jacobian), in Pinocchio's conventions. Pinocchio stays the reference: a lane is built
only when its F and G equal Pinocchio's (the constraint models' ``calc``/``jacobian``,
``Jlog6``, ``getFrameJacobian``) at two configurations to 1e-12, and tests/test_native.py
and tests/test_native6.py compare the lanes with the Python path on every robot they
apply to.

The C module is built at install time (a C compiler; ``pip install`` goes on without it;
setup.py). Without it, :data:`AVAILABLE` is False and every solve takes the Python path: the
same configurations up to rounding. The module carries the sha256 of the source it was
built from (``SOURCE_SHA256``, compiled in by setup.py): where the source is beside this
file (a checkout, an editable install) and its sha256 differs (``_native.c`` edited and the
module not rebuilt; a module built by hand without the hash), the module is not used either
(:data:`UNAVAILABLE_REASON` says why and what to run).
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from types import ModuleType

import numpy as np
import pinocchio as pin

from pkm.core.constraints import jlog6_rows, passive_plan
from pkm.core.joints import PRISMATIC, REVOLUTE

__all__ = [
    "AVAILABLE",
    "SOURCE",
    "UNAVAILABLE_REASON",
    "ForwardLane",
    "NativeLane",
    "build_lane",
    "forward_lane",
    "stale_reason",
]

#: The C source of the module (absent from a wheel install).
SOURCE = Path(__file__).with_name("_native.c")
_REBUILD = (
    "run the install command again (pip install -e . in a checkout; docs/community.md gives the gcc command "
    "that builds it in place with the hash)"
)


def stale_reason(module: ModuleType, source: Path = SOURCE) -> str | None:
    """Why the compiled ``module`` is not built from ``source``, or None when it is (its
    ``SOURCE_SHA256`` is the sha256 of the file) or nothing can tell (no readable source:
    a wheel install).

    Args:
        module: The C module (``pkm.core._native``).
        source: Its C source.

    Returns:
        None, or a sentence naming the module, the source and the command that rebuilds it.
    """
    try:
        digest = hashlib.sha256(source.read_bytes()).hexdigest()
    except OSError:  # no source beside the module (a wheel install): nothing to compare
        return None
    built = getattr(module, "SOURCE_SHA256", None)
    if built == digest:
        return None
    name = getattr(module, "__file__", None) or module.__name__
    if not isinstance(built, str):
        return (
            f"{name} carries no sha256 of its source (built without setup.py's "
            f"-DPKM_NATIVE_SOURCE_SHA256), so it may not be {source}'s: {_REBUILD}"
        )
    return (
        f"{name} was built from another version of {source} (sha256 {built[:12]}..., now {digest[:12]}...): {_REBUILD}"
    )


try:
    from pkm.core import _native
except ImportError as e:  # not compiled: the Python path
    _native = None  # type: ignore[assignment]
    _reason: str | None = f"pkm.core._native is not built (no C compiler at install?): {e}"
else:
    _reason = stale_reason(_native)
    if _reason is not None:  # stale: the Python path
        _native = None  # type: ignore[assignment]

#: True when the C module was built from the source beside it (or no source is there) and imports.
AVAILABLE = _native is not None
#: Why :data:`AVAILABLE` is False (not built, or built from another version of :data:`SOURCE`); None when True.
UNAVAILABLE_REASON: str | None = _reason

_CHECK_TOL = 1e-12  # largest |F - F_pin|, |G - G_pin| (relative to 1 + |.|) of an accepted plan
#: The lane takes tolerances >= this times (1 + the robot's size, m): twice the machine
#: epsilon (at tol 1e-16 on the five-bar, 3 targets in 150 converged in the lane but not
#: in the Python path; none at 3e-16).
_ROUNDING = 2.0 * float(np.finfo(float).eps)


class NativeLane:
    """A compiled plan of one inverse problem (immutable; shared by threads).

    Attributes:
        plan: The C plan (a capsule).
        nv: Coordinates (q = v).
        nrows: Rows of F (every closure row and the task rows).
        solve: ``solve(plan, q0, out, target, tol) -> (code, evaluations)``; code 0: out is
            a converged configuration on the seed's modes within the limits; 4: the same,
            with a joint outside its limits (revolutes may be wrapped into them); else
            handed back.
        min_tol: The smallest tol (m) the lane is used for: :data:`_ROUNDING` times
            (1 + the robot's size in m). Below it, the lane's rounding and Pinocchio's
            (about 1e-16 times the size each) decide whether a residual is <= tol, so
            the lane and the Python path could decide differently.
    """

    __slots__ = ("min_tol", "nrows", "nv", "plan", "solve")

    def __init__(self, plan, nv: int, nrows: int, min_tol: float = 0.0):
        self.plan, self.nv, self.nrows, self.min_tol = plan, nv, nrows, min_tol
        self.solve = _native.solve

    def evaluate(self, q: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F, G) of the C lane at q, rows [live closure rows; task rows; structurally
        zero closure rows] (the layout of :class:`pkm.core.inverse._Fast`)."""
        F = np.empty(self.nrows)
        G = np.empty((self.nrows, self.nv))
        _native.evaluate(
            self.plan, np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(target, dtype=float), F, G
        )
        return F, G


def _joint_rows(m: pin.Model):
    """(ints, doubles) of the joints 1..njoints-1, or None where a joint is not supported."""
    ints: list[int] = []
    dbl: list[float] = []
    for j in range(1, m.njoints):
        jm = m.joints[j]
        name = jm.shortname()
        if name in REVOLUTE:
            kind = 0
        elif name in PRISMATIC:
            kind = 1
        else:
            return None
        if jm.nq != 1 or jm.nv != 1 or jm.idx_q != jm.idx_v:
            return None
        jd = jm.createData()
        jm.calc(jd, np.zeros(1))
        S = np.asarray(jd.S, dtype=float).reshape(6)
        axis = S[3:] if kind == 0 else S[:3]
        if not abs(float(np.linalg.norm(axis)) - 1.0) <= 1e-12:
            return None
        M = m.jointPlacements[j]
        ints += [int(m.parents[j]), kind, int(jm.idx_q)]
        dbl += M.rotation.reshape(9).tolist() + M.translation.tolist() + axis.tolist()
    return ints, dbl


def _make_plan(robot, nt: int, frame, axes, pas, squares, limits, newton_iter: int, max_step: float, six: bool = False):
    """The C plan of a robot's joints and '3d' closures with ``nt`` task rows (``axes``)
    of ``frame`` (a ``pin.Frame``; None with nt = 0), the columns ``pas`` of the passive
    block, the flags (square passive block, square system), ``limits`` ((idx_q, lo, hi)
    each), or None where the robot is not one the C module handles. ``six``: a forward
    plan (nt = 0) that may hold '6d' closures too (``make_plan6``: each '6d' closure takes
    two slots of three rows, at its rows of the stacked residual)."""
    from pkm.core import inverse as inv  # the constants of the Python path (no import cycle at load)

    m = robot.model
    nc = robot.constraints.size
    kinds = robot.constraints.kinds
    sizes = [int(cm.residualSize()) for cm in robot.constraints.models]
    if (
        not robot.euclidean
        or robot.floating
        or not nc
        or any(k not in (("3d", "6d") if six else ("3d",)) for k in kinds)
        or sizes != [3 if k == "3d" else 6 for k in kinds]
        or sum(sizes) != nc
    ):
        return None
    joints = _joint_rows(m)
    if joints is None:
        return None
    ji, jd = joints
    ints = [
        _native.PLAN_VERSION,
        m.njoints,
        m.nv,
        nc // 3,
        int(robot.constraint_rows.size),
        nt,
        int(frame.parentJoint) if frame is not None else 0,
        len(pas),
        int(squares[0]),
        int(squares[1]),
        len(limits),
        newton_iter,
        *ji,
    ]
    dbl = list(jd)
    slots: list[int] = []  # per slot of three rows: 0 '3d', 1 and 2 the two slots of a '6d' closure
    extra: list[float] = []  # per slot: c2's rotation (make_plan6)
    for cm, kind in zip(robot.constraints.models, kinds, strict=True):
        for part in (0, 1) if kind == "6d" else (0,):
            ints += [int(cm.joint1_id), int(cm.joint2_id)]
            dbl += cm.joint1_placement.rotation.reshape(9).tolist() + cm.joint1_placement.translation.tolist()
            dbl += cm.joint2_placement.translation.tolist()
            slots.append(part + 1 if kind == "6d" else 0)
            extra += cm.joint2_placement.rotation.reshape(9).tolist()
    ints += [int(i) for i in robot.constraint_rows.tolist()]
    ints += [int(i) for i in axes]
    ints += [int(i) for i in pas]
    ints += [int(e[0]) for e in limits]
    dbl += frame.placement.translation.tolist() if frame is not None else [0.0, 0.0, 0.0]
    for e in limits:
        dbl += [float(e[1]), float(e[2])]
    dbl += [inv.ACCEPT_TOL, max_step, inv._CONTRACTION]
    if not all(math.isfinite(v) for v in dbl + extra):
        return None
    try:
        if six:
            from pkm.core import forward as fwd
            from pkm.core.constraints import RANK_RTOL, ZERO_ROW_TOL

            extra += [fwd._EXACT_ABOVE, RANK_RTOL * RANK_RTOL, ZERO_ROW_TOL]
            return _native.make_plan6(
                np.array(ints, dtype=np.int64),
                np.array(dbl, dtype=float),
                np.array(slots, dtype=np.int64),
                np.array(extra, dtype=float),
            )
        return _native.make_plan(np.array(ints, dtype=np.int64), np.array(dbl, dtype=float))
    except ValueError:
        return None


def build_lane(prob, fast, square: bool = True) -> NativeLane | None:
    """The compiled lane of an inverse problem, or None where it does not apply (no C
    module, a joint type or a system it does not handle, or its numbers not those of the
    Python fast path ``fast``: :class:`pkm.core.inverse._Fast`). ``square=False`` (tests)
    also builds the plans of systems that are not square, which the C module only
    evaluates."""
    if _native is None or fast is None:
        return None
    from pkm.core import inverse as inv

    robot = prob.robot
    nv = robot.model.nv
    if (square and fast.ncl + fast.n != nv) or not fast.all_cols:
        return None
    limits = [(e[1], e[2], e[3]) for e in prob.limits]  # (idx_v = idx_q here, lo, hi)
    plan = _make_plan(
        robot,
        fast.n,
        robot.model.frames[prob.fid],
        prob.order,
        prob.sign_pas.tolist(),
        (prob.square_pas, prob.square_all),
        limits,
        inv._NEWTON_ITER,
        inv._MAX_STEP,
    )
    if plan is None:
        return None
    lane = NativeLane(plan, nv, robot.constraints.size + fast.n, _ROUNDING * (1.0 + _size(robot)))
    return lane if _agrees(lane, prob, fast) else None


def _home_or_neutral(robot) -> np.ndarray:
    """Where the lanes are checked and sized: the robot's home, else (no home) its neutral
    configuration (a new array)."""
    q = robot._home_or_none()
    return pin.neutral(robot.model) if q is None else q.copy()


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """a equals b to :data:`_CHECK_TOL` relative to 1 + |b| (the same shape; NaN: False)."""
    return a.shape == b.shape and bool((np.abs(a - b) <= _CHECK_TOL * (1.0 + np.abs(b))).all())


def _checked_at(robot, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The two configurations a lane is checked at: home (or neutral) and one 0.2 rad/m
    away in every coordinate, drawn with ``seed``."""
    q0 = _home_or_neutral(robot)
    return q0, q0 + np.random.default_rng(seed).uniform(-0.2, 0.2, q0.size)


def _size(robot) -> float:
    """A bound of the distance of the robot's points from the world origin near home (m):
    the farthest joint origin at home plus the longest frame or closure-point offset."""
    m = robot.model
    q0 = _home_or_neutral(robot)
    data = m.createData()
    pin.forwardKinematics(m, data, q0)
    far = max(float(np.linalg.norm(data.oMi[j].translation)) for j in range(m.njoints))
    offsets = [float(np.linalg.norm(f.placement.translation)) for f in m.frames]
    for cm in robot.constraints.models:
        offsets += [float(np.linalg.norm(cm.joint1_placement.translation))]
        offsets += [float(np.linalg.norm(cm.joint2_placement.translation))]
    return far + max(offsets, default=0.0)


class ForwardLane:
    """The compiled lane of forward kinematics of one robot (immutable; shared by threads).

    A robot with '6d' closures has a plan of ``make_plan6`` (its passive block square or
    wide; its ``follow`` hands back: home's Newton steps take the exact Jacobian of log6
    and a pseudo-inverse).

    Attributes:
        plan: The C plan (a capsule).
        nv: Coordinates (q = v).
        run: ``run(plan, q0, out, tol2, max_iter, window) -> (code, evaluations, |r|^2)``:
            code 0: out closes every loop to |r|^2 <= tol2 with the passive joints inside
            their limits (1e-9 slack); else handed back.
        follow: ``follow(plan, q0, trial, out, tol, newton_iter, contraction) -> (code,
            evaluations)``: the first attempt of :func:`pkm.core.home.follow` (Newton from
            ``trial``, q0 with the segment's end values, keeping q0's sign of the passive
            block's determinant); code 0: out closes to |r| <= tol; else handed back.
    """

    __slots__ = ("follow", "nv", "plan", "run")

    def __init__(self, plan, nv: int):
        self.plan, self.nv = plan, nv
        self.run = _native.forward
        self.follow = _native.follow


def forward_lane(robot) -> ForwardLane | None:
    """The compiled lane of ``robot``'s forward kinematics (cached on the robot), or None
    where it does not apply: no C module, a joint or closure it does not handle, a passive
    block that is not square (as many closure rows not structurally zero as passive
    coordinates), or its residual and Jacobian not Pinocchio's (checked at home and at a
    configuration away from it, to 1e-12)."""
    cached = robot.__dict__.get("_native_forward", False)
    if cached is not False:
        return cached
    # None while the lane is made: its check needs the robot's home, whose forward kinematics
    # (a nested call) then takes the Python path instead of making the lane again, forever
    robot.__dict__["_native_forward"] = None
    try:
        lane = _make_forward_lane(robot)
    except BaseException:
        robot.__dict__.pop("_native_forward", None)
        raise
    robot.__dict__["_native_forward"] = lane
    return lane


def _make_forward_lane(robot) -> ForwardLane | None:
    """The lane of :func:`forward_lane`, made and checked (None: it does not apply)."""
    lane = None
    if _native is not None:
        from pkm.core import forward as fwd

        pas = robot.passive_idx_v.tolist()
        m = robot.constraint_rows.size
        six = "6d" in robot.constraints.kinds
        if (
            pas
            and (m == len(pas) or (six and 0 < m < len(pas)))
            and robot.actuated_idx_v.size
            and (not six or passive_plan(robot).gram)  # else Python's steps are the SVD's
        ):
            limits = [(e[0], e[1], e[2]) for e in fwd.passive_limits(robot)]
            plan = _make_plan(robot, 0, None, [], pas, (False, False), limits, 1, fwd._MAX_STEP, six)
            if plan is not None:
                lane = ForwardLane(plan, robot.model.nv)
                if not _closures_agree(lane, robot):
                    lane = None
    return lane


def _closures_agree(lane: ForwardLane, robot) -> bool:
    """The C plan's closure residual and Jacobian equal Pinocchio's (the constraint models'
    ``calc`` and ``jacobian``: ``log6`` and the relative twist for '6d' closures), and for
    '6d' closures the exact derivative too (``Jlog6(c2Mc1)`` times it, as
    :func:`pkm.core.forward._fill` takes it above ``_EXACT_ABOVE``), at two
    configurations; on scratch buffers (the lane is made inside a caller's solve)."""
    cons, b = robot.constraints, robot._new_buffers()
    rows = robot.constraint_rows
    order = np.concatenate([rows, np.setdiff1d(np.arange(cons.size), rows)])
    six = "6d" in cons.kinds
    for q in _checked_at(robot, 1):
        for exact in (False, True) if six else (False,):
            F = np.empty(cons.size)  # new each time: an entry the plan does not write is not the last one's
            G = np.empty((cons.size, lane.nv))
            if six:
                _native.evaluate6(lane.plan, q, F, G, exact)
            else:
                _native.evaluate(lane.plan, q, np.zeros(0), F, G)
            r, J = cons.new_arrays()
            cons.residual_jacobian(robot.model, b.data, b.constraint_datas, q, r, J, exact=False)
            if exact:  # what pkm.core.forward._fill takes (at a rotation of pi: its side of log's cut)
                for sl, cd, kind in zip(cons.slices, b.constraint_datas, cons.kinds, strict=True):
                    if kind == "6d":
                        J[sl] = jlog6_rows(cd, J[sl])
            if not (_same(F, r[order]) and _same(G, J[order])):
                return False
    return True


def _agrees(lane: NativeLane, prob, fast) -> bool:
    """The lane's F and G equal the Python fast path's (Pinocchio's numbers) at home and at
    a configuration away from it, to :data:`_CHECK_TOL` relative to 1 + |value|."""
    saved = prob.target.copy(), list(prob.target_list)
    try:
        prob.target = np.linspace(0.1, 0.3, prob.n)
        prob.target_list = prob.target.tolist()
        for q in _checked_at(prob.robot, 0):
            F, G = lane.evaluate(q, prob.target)
            Fp, Gp = fast.evaluate(q)
            Gp = fast.matrix(Gp) if isinstance(Gp, tuple) else np.asarray(Gp)
            if not (_same(F, np.asarray(Fp, dtype=float)) and _same(G, Gp)):
                return False
    finally:
        prob.target, prob.target_list = saved[0], saved[1]
    return True
