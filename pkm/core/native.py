"""The compiled lane of closed-loop inverse kinematics (the C module ``pkm.core._native``).

:func:`pkm.core.inverse.inverse` spends most of a warm solve in the Python glue around
microsecond Pinocchio calls. For the robots of its fast path whose system is square
(revolute and prismatic joints only, '3d' closures, a translational task in the world,
as many closure and task rows as coordinates: the five-bar, the biglide, the Delta) this
module hands the common case of a solve to one C call: the first attempt of the
continuation (Newton's iteration from the seed over the whole segment), with the checks
and decisions of the Python path (seed closed, contraction, the mode determinants' signs,
the limits). Anything else is handed back, and the Python path decides from the start.

The kinematics of the C lane are its own (forward kinematics of the joint tree, the
'3d' residual ``R1^T (p2 - p1)`` and its exact derivative, the task point and its
Jacobian), in Pinocchio's conventions. Pinocchio stays the reference: a lane is built
only when its F and G equal those of the Python fast path (Pinocchio's
``computeJointJacobians``, the constraint models' ``calc``/``jacobian``,
``getFrameJacobian``) at two configurations to 1e-12, and tests/test_native.py compares
the lane with the Python path on every robot it applies to.

The C module is built at install time (a C compiler; ``pip install`` goes on without it).
Without it, :data:`AVAILABLE` is False and every solve takes the Python path: the same
configurations up to rounding.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

try:
    from pkm.core import _native
except ImportError:  # not compiled: the Python path
    _native = None  # type: ignore[assignment]

__all__ = ["AVAILABLE", "NativeLane", "build_lane"]

#: True when the C module was built and imports.
AVAILABLE = _native is not None

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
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
        if name in _REVOLUTE:
            kind = 0
        elif name in _PRISMATIC:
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


def build_lane(prob, fast, square: bool = True) -> NativeLane | None:
    """The compiled lane of an inverse problem, or None where it does not apply (no C
    module, a joint type or a system it does not handle, or its numbers not those of the
    Python fast path ``fast``: :class:`pkm.core.inverse._Fast`). ``square=False`` (tests)
    also builds the plans of systems that are not square, which the C module only
    evaluates."""
    if _native is None or fast is None:
        return None
    from pkm.core import inverse as inv  # the constants of the Python path (no import cycle at load)

    robot = prob.robot
    m = robot.model
    nv = m.nv
    ncl, nt, nc = fast.ncl, fast.n, robot.constraints.size
    if (square and ncl + nt != nv) or not fast.all_cols or nc % 3 or len(robot.constraints.models) * 3 != nc:
        return None
    joints = _joint_rows(m)
    if joints is None:
        return None
    ji, jd = joints
    frame = m.frames[prob.fid]
    limits = prob.limits
    ints = [
        _native.PLAN_VERSION,
        m.njoints,
        nv,
        nc // 3,
        ncl,
        nt,
        int(frame.parentJoint),
        int(prob.sign_pas.size),
        int(prob.square_pas),
        int(prob.square_all),
        len(limits),
        inv._NEWTON_ITER,
        *ji,
    ]
    dbl = list(jd)
    for cm in robot.constraints.models:
        ints += [int(cm.joint1_id), int(cm.joint2_id)]
        dbl += cm.joint1_placement.rotation.reshape(9).tolist() + cm.joint1_placement.translation.tolist()
        dbl += cm.joint2_placement.translation.tolist()
    ints += [int(i) for i in robot.constraint_rows.tolist()]
    ints += [int(i) for i in prob.order]
    ints += [int(i) for i in prob.sign_pas.tolist()]
    ints += [int(e[1]) for e in limits]
    dbl += frame.placement.translation.tolist()
    for e in limits:
        dbl += [float(e[2]), float(e[3])]
    dbl += [inv.ACCEPT_TOL, inv._MAX_STEP, inv._CONTRACTION]
    if not all(math.isfinite(v) for v in dbl):
        return None
    try:
        plan = _native.make_plan(np.array(ints, dtype=np.int64), np.array(dbl, dtype=float))
    except ValueError:
        return None
    lane = NativeLane(plan, nv, nc + nt, _ROUNDING * (1.0 + _size(robot)))
    return lane if _agrees(lane, prob, fast) else None


def _size(robot) -> float:
    """A bound of the distance of the robot's points from the world origin near home (m):
    the farthest joint origin at home plus the longest frame or closure-point offset."""
    m = robot.model
    try:
        q0 = robot.home
    except Exception:  # noqa: BLE001 - no home: a neutral configuration
        q0 = pin.neutral(m)
    data = m.createData()
    pin.forwardKinematics(m, data, q0)
    far = max(float(np.linalg.norm(data.oMi[j].translation)) for j in range(m.njoints))
    offsets = [float(np.linalg.norm(f.placement.translation)) for f in m.frames]
    for cm in robot.constraints.models:
        offsets += [float(np.linalg.norm(cm.joint1_placement.translation))]
        offsets += [float(np.linalg.norm(cm.joint2_placement.translation))]
    return far + max(offsets, default=0.0)


def _agrees(lane: NativeLane, prob, fast) -> bool:
    """The lane's F and G equal the Python fast path's (Pinocchio's numbers) at home and at
    a configuration away from it, to :data:`_CHECK_TOL` relative to 1 + |value|."""
    robot = prob.robot
    try:
        q0 = robot.home
    except Exception:  # noqa: BLE001 - no home: a neutral configuration
        q0 = pin.neutral(robot.model)
    rng = np.random.default_rng(0)
    saved = prob.target.copy(), list(prob.target_list)
    try:
        prob.target = np.linspace(0.1, 0.3, prob.n)
        prob.target_list = prob.target.tolist()
        for q in (q0, q0 + rng.uniform(-0.2, 0.2, q0.size)):
            F, G = lane.evaluate(q, prob.target)
            Fp, Gp = fast.evaluate(q)
            Fp, Gp = np.asarray(Fp, dtype=float), fast.matrix(Gp) if isinstance(Gp, tuple) else np.asarray(Gp)
            if Fp.shape != F.shape or Gp.shape != G.shape:
                return False
            if not (np.abs(F - Fp) <= _CHECK_TOL * (1.0 + np.abs(Fp))).all():
                return False
            if not (np.abs(G - Gp) <= _CHECK_TOL * (1.0 + np.abs(Gp))).all():
                return False
    finally:
        prob.target, prob.target_list = saved[0], saved[1]
    return True
