"""The closed-loop robot: an immutable Pinocchio model plus its loop closures.

Follows Pinocchio's model/data split: a :class:`ClosedLoopRobot` holds the
``pin.Model`` and the constraint models and never changes after loading; the
``pin.Data`` work buffers are created per thread (see :meth:`buffers`), so one
robot can be used from several threads.
"""

from __future__ import annotations

import math
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from pkm.core.constraints import RANK_RTOL, ZERO_ROW_TOL, ConstraintStack
from pkm.core.forward import _solve
from pkm.core.forward import forward_many as _forward_many
from pkm.core.inverse import inverse as _inverse
from pkm.core.inverse import inverse_path as _inverse_path
from pkm.core.jacobian import _fast2 as _fast_jacobian
from pkm.core.jacobian import closed_loop_jacobian as _closed_loop_jacobian
from pkm.core.jacobian import closed_loop_jacobians as _closed_loop_jacobians
from pkm.core.sidecar import ClosureSpec
from pkm.core.task import Task, axes_name, parse_axes
from pkm.errors import ClosureSpecError, JointLimitError, PkmError, PkmWarning, UnreachableError
from pkm.util.text import brief

__all__ = ["RANK_RTOL", "Buffers", "ClosedLoopRobot"]

#: Entries below this (in every sampled configuration) mark a constraint row that is
#: zero by structure there, e.g. the z row of a planar point closure. Informational
#: (``constraint_rows``) and a shortcut for the Jacobian, which checks at each q that
#: those rows are exactly zero before it leaves them out: residuals always use every row.
_ZERO_ROW_TOL = ZERO_ROW_TOL
#: Largest |q| of a sampled coordinate without finite limits (rad or m).
_SAMPLE_SPAN = 1.0
_F64 = np.dtype(np.float64)
#: The row aliases, taken as plan keys as they are (other spellings: canonicalised first).
_PLAN_ROWS = ("xy", "xyz", "full")


@dataclass
class Buffers:
    """Per-thread Pinocchio work buffers of one robot.

    Attributes:
        data: Pinocchio ``Data``.
        constraint_datas: One constraint data per closure.
        plans: Jacobian plans by (frame, reference, rows).
        r, J: Stacked residual (rows,) and constraint Jacobian (rows, nv).
        r2, J2: A second pair (the trial point of the forward solver).
        errors: Each constraint data's ``constraint_position_error`` as a view that
            ``calc`` updates in place (read without an attribute lookup per call), or
            None when Pinocchio hands out copies.
        fast2: What the forward solver of two-passive robots reads, unpacked once
            (``pkm.core.forward._fast_state``).
        solver: What the general forward solver reads, unpacked once
            (``pkm.core.forward._solver_state``).
    """

    data: pin.Data
    constraint_datas: tuple
    plans: dict = field(default_factory=dict)
    r: np.ndarray | None = None
    J: np.ndarray | None = None
    r2: np.ndarray | None = None
    J2: np.ndarray | None = None
    errors: tuple | None = None
    fast2: tuple | None = None
    solver: tuple | None = None


def _selector(rows: np.ndarray):
    """A slice for contiguous row indices (a view when indexing), else the index array."""
    if rows.size and np.array_equal(rows, np.arange(rows[0], rows[0] + rows.size)):
        return slice(int(rows[0]), int(rows[0]) + int(rows.size))
    return rows


def _unlimited(lo: float, hi: float) -> bool:
    """A joint range meaning "no limit": infinite, or lower == upper (URDF's [0, 0])."""
    return lo == hi or not (math.isfinite(lo) and math.isfinite(hi))


class ClosedLoopRobot:
    """A robot with loop closures, loaded by :func:`pkm.load`.

    Attributes:
        name: Robot name (from the URDF).
        model: The ``pin.Model`` of the open-chain tree (treat as read-only).
        constraint_models: Pinocchio constraint models of the closures.
        constraints: The :class:`pkm.core.constraints.ConstraintStack` of those.
        spec: The parsed closure sidecar (None for a serial robot).
        actuated: Actuated joint names, in sidecar order (rho1, rho2, rho3 for
            the paper's machine).
        lower, upper: Limits of the actuated joints (m or rad); a joint whose
            URDF limits are equal (often 0 = 0 for "none") is unlimited.
        floating: True when the root joint is a free flyer (MJCF ``<freejoint>``):
            the base, whose pose is an input of :meth:`forward`, never solved for.
        base_idx_q, base_idx_v: Its coordinates (empty without one).
        passive_idx_v: Velocity indices of the passive joints (neither actuated nor base).
        mobility: Degrees of freedom of the closed-loop mechanism relative to its
            base: the number of its coordinates minus the rank of the constraint
            Jacobian at a closed configuration (idle motions included); see
            :mod:`pkm.core.mobility` and :attr:`mobility_info`.
        constraint_rows: Constraint rows not structurally zero at sampled
            configurations (informational: every row is always checked).
        urdf_xml: The URDF text the model was built from.
        package_dirs: Mesh search folders given to the loader.
        seed_function: ``fn(robot, actuated) -> q or None``, the seed of forward
            kinematics without a seed, given to this robot by the layer that loads it
            (the paper's machine: its analytic working mode); None: home's assembly
            mode (:mod:`pkm.core.home`).
    """

    #: Per robot, set by the layer that loads it (see ``pkm.describe.bundled``); None here.
    seed_function: Callable[[object, np.ndarray], np.ndarray | None] | None = None
    #: What the fast path of forward kinematics checks inputs against, set on first
    #: use (``pkm.core.forward._fast_inputs``; None where it does not apply).
    _forward_inputs: tuple | None | bool = False

    def __init__(
        self,
        model: pin.Model,
        constraint_models,
        spec: ClosureSpec | None,
        urdf_xml: str,
        package_dirs=None,
        source: str = "<xml>",
    ):
        self.model = model
        self._shape_q = (model.nq,)
        self.constraint_models = tuple(constraint_models)
        self.spec = spec
        self.name = model.name
        self.urdf_xml = urdf_xml
        self.package_dirs = list(package_dirs or [])
        self.source = source
        self.floating = bool(
            model.njoints > 1 and model.parents[1] == 0 and model.joints[1].shortname() == "JointModelFreeFlyer"
        )
        self.base_idx_q = np.arange(7 if self.floating else 0)
        self.base_idx_v = np.arange(6 if self.floating else 0)
        first = 2 if self.floating else 1
        if spec is None:
            self.actuated = tuple(model.names[j] for j in range(first, model.njoints) if model.joints[j].nv > 0)
        else:
            self.actuated = spec.actuated
        ids = [model.getJointId(n) for n in self.actuated]
        self.actuated_idx_q = np.array([model.joints[j].idx_q for j in ids], dtype=int)
        self.actuated_idx_v = np.array([model.joints[j].idx_v for j in ids], dtype=int)
        held = set(self.actuated_idx_v.tolist()) | set(self.base_idx_v.tolist())
        self.passive_idx_v = np.array([i for i in range(model.nv) if i not in held], dtype=int)
        self._passive_list = self.passive_idx_v.tolist()
        self._actuated_list = self.actuated_idx_v.tolist()
        self.lower = model.lowerPositionLimit[self.actuated_idx_q].copy()
        self.upper = model.upperPositionLimit[self.actuated_idx_q].copy()
        # URDFs often write lower = upper = 0 for "no limits": treat as unlimited
        free = self.lower == self.upper
        self.lower[free], self.upper[free] = -np.inf, np.inf
        #: True when every joint has nq = nv = 1 (q and v coordinates coincide)
        self.euclidean = model.nq == model.nv and all(model.joints[j].nq == 1 for j in range(1, model.njoints))
        self._local = threading.local()
        self._lock = threading.Lock()
        self.constraints = ConstraintStack(model, self.constraint_models)
        self.residual_size = self.constraints.size
        self.constraint_rows, self._generic_rank = self._structure()
        rows = self.constraint_rows
        self._row_sel = _selector(rows)
        zero = np.setdiff1d(np.arange(self.residual_size), rows)
        self._zero_sel = _selector(zero) if zero.size else None
        self._row_list, self._zero_list = rows.tolist(), zero.tolist()
        #: two passive joints and two rows not structurally zero: closed-form 2 x 2 shortcuts
        self._square2 = self.passive_idx_v.size == 2 and rows.size == 2
        #: and one '3d' closure, q and v coordinates alike: the Python-float fast paths
        #: of forward (pkm.core.forward._attempt2) and jacobian (pkm.core.jacobian._fast2)
        self._fast2 = self._square2 and self.constraints.kinds == ("3d",) and self.euclidean
        self._lower_list, self._upper_list = self.lower.tolist(), self.upper.tolist()
        for a in (
            self.actuated_idx_q,
            self.actuated_idx_v,
            self.passive_idx_v,
            self.lower,
            self.upper,
            self.constraint_rows,
            self.base_idx_q,
            self.base_idx_v,
        ):
            a.setflags(write=False)
        from pkm.core.mobility import analyze_robot

        self._home_lock = threading.RLock()
        if spec is not None:
            for key in ("effector", "reference"):
                name = getattr(spec, key, None)
                if name is not None and (name != "world" or key == "effector") and not model.existFrame(name):
                    raise ClosureSpecError(f"{spec.source}: {key} names unknown frame {brief(name)}")
            if spec.effector is not None and spec.effector == spec.reference:
                raise ClosureSpecError(
                    f"{spec.source}: effector and reference name the same frame {brief(spec.effector)} (its task "
                    "coordinates would always be zero)"
                )
            if spec.home is not None:
                if len(spec.home) != len(self.actuated):
                    raise ClosureSpecError(f"{spec.source}: 'home' must list {len(self.actuated)} actuator values")
                for n, v, lo, hi in zip(self.actuated, spec.home, self._lower_list, self._upper_list, strict=True):
                    if not lo - 1e-12 <= v <= hi + 1e-12:
                        raise ClosureSpecError(
                            f"{spec.source}: home value {v:.6g} of '{n}' is outside its limits [{lo:.6g}, {hi:.6g}]"
                        )
        self.mobility_info = analyze_robot(self)
        self._ready = True  # home and the default task may be computed from now on (lazily)
        self._warn_still()

    def _warn_still(self) -> None:
        """One PkmWarning when the default task's frame cannot move relative to its
        reference (:func:`pkm.core.home.moving_joints`: no joint between them); none for
        a robot without joints to move (nothing of it moves) or default frames that
        ``robot.task`` refuses (it says why)."""
        from pkm.core.home import default_frames, still_message

        if self.model.nv == self.base_idx_v.size:
            return
        try:
            frame, reference = default_frames(self)
        except ClosureSpecError:
            return
        msg = still_message(self, frame, reference)
        if msg is not None:
            warnings.warn(
                f"{self.source}: the default task's {msg}; robot.inverse and analyses of that task raise PkmError "
                "(the sidecar's effector: names the frame to use)",
                PkmWarning,
                stacklevel=4,
            )

    @property
    def mobility(self) -> int:
        """Degrees of freedom of the closed mechanism (see :mod:`pkm.core.mobility`)."""
        return self.mobility_info.mobility

    def _block2(self, Jl: list):
        """(a, b, c, d, i0, i1): the 2 x 2 passive block [[a, b], [c, d]] of a constraint
        Jacobian given as nested lists, on its rows i0, i1, when its other rows are
        exactly zero at this configuration (checked: never assumed); else None. Only for
        robots with ``_square2``."""
        for i in self._zero_list:
            if any(Jl[i]):
                return None
        i0, i1 = self._row_list
        p0, p1 = self._passive_list
        r0, r1 = Jl[i0], Jl[i1]
        return r0[p0], r0[p1], r1[p0], r1[p1], i0, i1

    # -- buffers -----------------------------------------------------------------
    def buffers(self) -> Buffers:
        """This thread's work buffers (created on first use)."""
        b = getattr(self._local, "buffers", None)
        if b is None:
            b = self._local.buffers = self._new_buffers()
        return b

    def _new_buffers(self) -> Buffers:
        """A new set of work buffers (this thread's, or scratch buffers for work done in the
        middle of another computation on this thread's: sampling a plan lazily must not
        move the configuration placed in this thread's ``data``)."""
        b = Buffers(self.model.createData(), tuple(cm.createData() for cm in self.constraint_models))
        b.r, b.J = self.constraints.new_arrays()
        b.r2, b.J2 = self.constraints.new_arrays()
        errors = tuple(cd.constraint_position_error for cd in b.constraint_datas)
        again = tuple(cd.constraint_position_error for cd in b.constraint_datas)
        if all(  # views of the same memory each time, not copies
            not e.flags.owndata and e.ctypes.data == f.ctypes.data for e, f in zip(errors, again, strict=True)
        ):
            b.errors = errors
        return b

    # -- constraint evaluation -----------------------------------------------------
    def constraint_residual(self, q, buffers: Buffers | None = None) -> np.ndarray:
        """Stacked closure residuals at q, every row (m for '3d'; m and rad, log6, for '6d').

        Returns:
            New array (residual_size,).
        """
        q = self.check_q(q)
        b = buffers or self.buffers()
        return self.constraints.residual(self.model, b.data, b.constraint_datas, q, np.zeros(self.residual_size))

    def constraint_jacobian(self, q, buffers: Buffers | None = None) -> np.ndarray:
        """Exact derivative of :meth:`constraint_residual`, shape (residual_size, nv).

        Runs ``computeJointJacobians`` and each constraint's ``calc`` first (a
        Jacobian taken without ``calc`` is silently stale).
        """
        q = self.check_q(q)
        b = buffers or self.buffers()
        r, J = self.constraints.new_arrays()
        if self.model.nv and self.residual_size:
            self.constraints.residual_jacobian(self.model, b.data, b.constraint_datas, q, r, J, exact=True)
        return J

    def _configurations(self, Q) -> np.ndarray:
        Q = self._floats(Q, "configurations")
        if Q.ndim != 2 or Q.shape[1] != self.model.nq:
            raise PkmError(f"configurations must have shape (N, nq = {self.model.nq}), got {Q.shape}")
        if not np.isfinite(Q).all():
            raise PkmError(f"configuration {int(np.argwhere(~np.isfinite(Q))[0, 0])} has non-finite entries")
        return Q

    def constraint_jacobians(self, Q) -> np.ndarray:
        """:meth:`constraint_jacobian` at many configurations (the same numbers).

        Args:
            Q: Configurations, shape (N, nq).

        Returns:
            New array (N, residual_size, nv).

        Raises:
            PkmError: wrong shape or non-finite entries (names the first configuration).
        """
        Q = self._configurations(Q)
        out = np.zeros((Q.shape[0], self.residual_size, self.model.nv))
        if self.model.nv and self.residual_size:
            b = self.buffers()
            r = np.zeros(self.residual_size)
            rj, model, data, cds = self.constraints.residual_jacobian, self.model, b.data, b.constraint_datas
            for k in range(Q.shape[0]):
                rj(model, data, cds, Q[k], r, out[k], exact=True)
        return out

    def frame_positions(self, Q, frame: str | None = None, reference: str = "world") -> np.ndarray:
        """:meth:`frame_position` at many configurations (the same numbers); ``frame``
        defaults to ``robot.task.frame``.

        Args:
            Q: Configurations, shape (N, nq).

        Returns:
            New array (N, 3), m.

        Raises:
            PkmError: unknown frame, wrong shape or non-finite entries.
        """
        Q = self._configurations(Q)
        fid = self.frame_id(self.task.frame if frame is None else frame)
        rid = None if reference == "world" else self.frame_id(reference)
        b = self.buffers()
        model, data = self.model, b.data
        fk, ufp = pin.forwardKinematics, pin.updateFramePlacement
        out = np.empty((Q.shape[0], 3))
        for k in range(Q.shape[0]):
            fk(model, data, Q[k])
            p = ufp(model, data, fid).translation
            if rid is None:
                out[k] = p
            else:
                M = ufp(model, data, rid)
                out[k] = M.rotation.T @ (p - M.translation)
        return out

    def _sample_configurations(self, n: int = 3) -> list[np.ndarray]:
        """n configurations drawn (fixed random seed) within the joint limits, or within
        +-_SAMPLE_SPAN where a joint has none; other joints moved by a random velocity."""
        rng = np.random.default_rng(12345)
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        base = set(self.base_idx_v.tolist())
        out = []
        for _ in range(n):
            q = pin.neutral(self.model)
            v = np.zeros(self.model.nv)
            for j in range(1, self.model.njoints):
                jm = self.model.joints[j]
                if jm.nq == 1:
                    a, b_ = float(lo[jm.idx_q]), float(hi[jm.idx_q])
                    if _unlimited(a, b_):
                        a, b_ = -_SAMPLE_SPAN, _SAMPLE_SPAN
                    a, b_ = max(a, -10.0), min(b_, 10.0)
                    q[jm.idx_q] = rng.uniform(a, b_)
                elif jm.nv and jm.idx_v not in base:
                    v[jm.idx_v : jm.idx_v + jm.nv] = rng.uniform(-_SAMPLE_SPAN, _SAMPLE_SPAN, jm.nv)
            out.append(pin.integrate(self.model, q, v) if v.any() else q)
        return out

    def _structure(self) -> tuple[np.ndarray, int]:
        """Rows not structurally zero, and the generic rank of the constraint Jacobian
        (over the passive and actuated columns), from sampled (not closed) configurations."""
        if not self.constraint_models or self.model.nv == 0:
            return np.zeros(0, dtype=int), 0
        Js = [self.constraint_jacobian(q) for q in self._sample_configurations()]
        rows = np.flatnonzero(sum(np.abs(J).max(axis=1) for J in Js) > _ZERO_ROW_TOL)
        cols = np.setdiff1d(np.arange(self.model.nv), self.base_idx_v)
        rank = 0
        for J in Js:
            sv = np.linalg.svd(J[:, cols], compute_uv=False)
            rank = max(rank, int(np.sum(sv > RANK_RTOL * max(sv[0], 1.0))) if sv.size else 0)
        return rows, rank

    # -- validation --------------------------------------------------------------
    @staticmethod
    def _floats(values, what: str) -> np.ndarray:
        """A new float array of user numbers; complex values, booleans, text, integers
        beyond float range or other objects -> PkmError (an imaginary part is never
        dropped silently, True is not 1)."""
        try:
            raw = np.asarray(values)
        except (TypeError, ValueError, OverflowError):
            raise PkmError(f"{what} must be numbers, got {brief(values)}") from None
        kind = raw.dtype.kind
        if kind == "O":
            items = raw.ravel().tolist()
        elif not isinstance(values, np.ndarray) and kind in "iuf" and raw.size <= 10000:
            items = np.asarray(values, dtype=object).ravel().tolist()  # [True, 0.5] reads as floats
        else:
            items = ()
        if kind == "c" or any(isinstance(v, complex) for v in items):
            raise PkmError(f"{what} must be real numbers, got complex values {brief(values)}")
        if kind == "b" or any(isinstance(v, (bool, np.bool_)) for v in items):
            raise PkmError(f"{what} must be numbers, got booleans {brief(values)}")
        if kind not in "iuf" and kind != "O":
            raise PkmError(f"{what} must be numbers, got {brief(values)}")
        try:
            return np.array(raw, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise PkmError(f"{what} must be numbers, got {brief(values)}") from None

    def check_actuated(self, values) -> np.ndarray:
        """Validated copy of actuated values (m or rad), in sidecar order.

        Raises:
            PkmError: wrong length, complex or non-finite values.
            JointLimitError: a value outside its joint limits (names the joint).
        """
        if type(values) is np.ndarray and values.dtype == np.float64 and values.shape == (len(self.actuated),):
            # fast path: every value finite and within its limits (else the checks below say which is not)
            al = values.tolist()
            if math.isfinite(sum(al)):
                for v, lo, hi in zip(al, self._lower_list, self._upper_list, strict=True):
                    if not lo - 1e-12 <= v <= hi + 1e-12:
                        break
                else:
                    return values.copy()
        a = self._floats(values, "actuated values").reshape(-1)
        if a.size != len(self.actuated):
            raise PkmError(
                f"expected {len(self.actuated)} actuated values ({brief(', '.join(self.actuated), 200)}), got {a.size}"
            )
        for name, v, lo, hi in zip(self.actuated, a.tolist(), self.lower.tolist(), self.upper.tolist(), strict=True):
            if not math.isfinite(v):
                raise PkmError(f"joint '{name}': value {v} is not finite")
            if v < lo - 1e-12 or v > hi + 1e-12:
                raise JointLimitError(name, float(v), float(lo), float(hi))
        return a

    def check_q(self, q, copy: bool = True) -> np.ndarray:
        """Validated full configuration (Pinocchio order, nq entries): a copy, or with
        ``copy=False`` the argument itself when it already is a float64 array."""
        if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == self._shape_q:
            if not math.isfinite(sum(q.tolist())) and not np.isfinite(q).all():  # sum: cheaper than q.sum()
                raise PkmError(f"configuration has non-finite entries: {brief(q)}")
            return q.copy() if copy else q
        q = self._floats(q, "configuration")
        if q.shape != (self.model.nq,):
            raise PkmError(f"configuration must have nq = {self.model.nq} entries, got shape {q.shape}")
        if not np.isfinite(q).all():
            raise PkmError(f"configuration has non-finite entries: {brief(q)}")
        return q

    def frame_id(self, frame: str) -> int:
        """Id of a frame, or :class:`PkmError` naming it and the frames there are."""
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            names = sorted({f.name for f in self.model.frames})
            shown = ", ".join(names[:40]) + (f", ... ({len(names)} frames)" if len(names) > 40 else "")
            raise PkmError(f"unknown frame {brief(frame)}; frames: {shown}")
        try:
            return self.model.getFrameId(frame)
        except ValueError:  # several frames of that name (a link and a joint, say)
            same = [i for i, f in enumerate(self.model.frames) if f.name == frame]
            return next((i for i in same if self.model.frames[i].type == pin.FrameType.BODY), same[0])

    # -- home and the default task -------------------------------------------------
    def _home_or_none(self) -> np.ndarray | None:
        """Home (closed; computed once, on first use), or None while loading or when
        the robot does not close at its home values. Not a copy: do not modify."""
        if not self.__dict__.get("_ready"):
            return None
        found = self.__dict__.get("_home")
        if found is None:
            with self._home_lock:
                found = self.__dict__.get("_home")
                if found is None:
                    from pkm.core.home import home_configuration

                    q = home_configuration(self)
                    if q is not None:
                        q = q.copy()
                        q.setflags(write=False)
                    found = (q,)
                    self.__dict__["_home"] = found
        return found[0]

    @property
    def home(self) -> np.ndarray:
        """The home configuration (a new closed configuration, nq): the sidecar's
        ``home:`` actuator values, else an MJCF keyframe ``home``, else the values the
        loader closed the robot at (:mod:`pkm.core.home`). Forward kinematics without
        a seed stays on its assembly mode.

        Raises:
            UnreachableError: the robot does not close at its home values.
        """
        q = self._home_or_none()
        if q is None:
            from pkm.core.home import home_values

            raise UnreachableError(
                f"'{self.name}' does not close at its home actuator values "
                f"{np.round(home_values(self), 6).tolist()} (m or rad); give 'home:' in its sidecar"
            )
        return q.copy()

    @property
    def task(self):
        """The robot's default :class:`pkm.core.task.Task` (frame, reference, rows): the
        sidecar's ``effector:`` / ``reference:``, the community's ``effector`` frame, or
        the last frame of the longest branch, in ``world``; rows: the sidecar's ``rows:``,
        else the translational ones the frame moves along at home, at most as many as the
        degrees of freedom that move frames (mobility less idle motions; mobility 1: the
        one axis of the largest motion at home), see :func:`pkm.core.home.default_task`."""
        t = self.__dict__.get("_task")
        if t is None:
            from pkm.core.home import default_task

            t = default_task(self)
            if self.__dict__.get("_ready"):
                self.__dict__["_task"] = t
        return t

    # -- kinematics (delegates) ------------------------------------------------------
    def default_seed(self, actuated) -> np.ndarray:
        """The seed configuration used when ``forward`` gets none.

        The answer of this robot's ``seed_function`` (given by the layer that loaded it:
        the paper's machine has its analytic working mode, docs/model.md section 2),
        else of a seed function registered with :func:`pkm.core.hooks.register_seed`,
        else home's configuration continued along the segment of actuator values to
        ``actuated`` (closed, on home's assembly mode: :func:`pkm.core.home.branch_seed`),
        else (no home) the neutral configuration with the actuated values set.

        Raises:
            UnreachableError: home's branch does not reach ``actuated``.
        """
        from pkm.core.forward import default_seed

        return default_seed(self, self.check_actuated(actuated))

    #: Closed-loop forward kinematics (globally convergent damped least squares):
    #: ``robot.forward(actuated_values, seed=None, *, base_pose=None, tol=1e-12,
    #: max_iter=100)``, the function ``pkm.core.forward._solve`` bound as the method
    #: (one call less per solve); its docstring gives the arguments. Without a seed
    #: the result is on home's assembly mode (:meth:`default_seed`); ``seed=`` picks one.
    forward = _solve
    #: Forward kinematics of many samples in one call (batch entry point of analyses):
    #: ``robot.forward_many(actuated (N, n_actuated), seeds=None, *, base_pose=None,
    #: tol=1e-12, max_iter=100) -> (Q (N, nq), solved (N,))``; see
    #: ``pkm.core.forward.forward_many``.
    forward_many = _forward_many

    def jacobians(self, Q, frame=None, reference=None, rows=None) -> np.ndarray:
        """:meth:`jacobian` at many closed configurations Q (N, nq): array (N, len(rows),
        n_actuated), the same numbers, with the same defaults (``robot.task``; see
        :func:`pkm.core.jacobian.closed_loop_jacobians`; errors name the first offending
        configuration)."""
        return _closed_loop_jacobians(self, Q, frame, reference, rows)

    def _jacobian_key(self, frame, reference, rows) -> tuple:
        """(frame, reference, rows) of a Jacobian request, the defaults from :attr:`task`
        and the rows in their canonical spelling (the key of the Jacobian plans, which
        take any row set)."""
        if isinstance(frame, Task):
            if reference is not None or rows is not None:
                raise PkmError("give either a Task or frame/reference/rows, not both")
            frame, reference, rows = frame.frame, frame.reference, frame.axes
        if frame is None or reference is None or rows is None:
            d = self.task
            frame = d.frame if frame is None else frame
            reference = d.reference if reference is None else reference
            rows = d.axes if rows is None else rows
        if isinstance(rows, str) and rows in _PLAN_ROWS:
            return frame, reference, rows
        return frame, reference, axes_name(parse_axes(rows))

    def jacobian(self, q, frame=None, reference=None, rows=None) -> np.ndarray:
        """Closed-loop Jacobian: velocity of ``frame`` relative to ``reference`` (in
        ``reference``) per actuated rate, rows in the task's order.

        Args:
            q: A closed configuration.
            frame: Frame name, or a :class:`pkm.core.task.Task`; default ``robot.task``.
            reference: Frame name or ``"world"``; default ``robot.task.reference``.
            rows: Task rows (``"xy"``, ``"x,y,rz"``, a sequence); default ``robot.task.axes``.

        For the paper's machine (whose sidecar declares ``effector: tool``,
        ``reference: table``) the defaults give J_op (eq. 13), in the table frame,
        m/s per m/s. See :func:`pkm.core.jacobian.closed_loop_jacobian`.
        """
        if frame is None or reference is None or rows is None:
            key = self.__dict__.get("_default_key") if frame is None and reference is None and rows is None else None
            if key is None:
                key = self._jacobian_key(frame, reference, rows)
                if frame is None and reference is None and rows is None:
                    self.__dict__["_default_key"] = key
            frame, reference, rows = key
        elif not (isinstance(rows, str) and rows in _PLAN_ROWS) or isinstance(frame, Task):
            frame, reference, rows = self._jacobian_key(frame, reference, rows)
        b = getattr(self._local, "buffers", None) or self.buffers()
        try:
            plan = b.plans.get((frame, reference, rows))
        except TypeError:  # unhashable (a list as frame): closed_loop_jacobian says what is wrong
            plan = None
        if (  # the fast path of closed_loop_jacobian, one call less
            plan is not None
            and plan.fast is not None
            and type(q) is np.ndarray
            and q.dtype is _F64
            and q.shape == self._shape_q
            and math.isfinite(sum(q.tolist()))
        ):
            return _fast_jacobian(self, b, plan, q)
        return _closed_loop_jacobian(self, q, frame, reference, rows)

    def inverse(self, target, frame=None, reference=None, rows=None, seed=None, *, tol: float = 1e-12) -> np.ndarray:
        """Closed-loop inverse kinematics: the closed configuration whose task
        coordinates equal ``target``, on the seed's working and assembly mode (default
        seed ``robot.home``); see :func:`pkm.core.inverse.inverse`.

        Args:
            target: Task coordinates in row order (m for x/y/z, rad for rx/ry/rz: the
                rotation vector's components, for a planar rz the angle about z), or a
                ``pin.SE3`` for six rows.
            frame: Effector frame, or a :class:`pkm.core.task.Task`; default ``robot.task.frame``.
            reference: Frame the target is given in; default ``robot.task.reference``.
            rows: Task rows; default ``robot.task.axes``.
            seed: Configuration choosing the modes; default ``robot.home``.
            tol: Closure residual and task error (m, rad), at most 1e-10.

        Raises:
            UnreachableError, SingularityError, JointLimitError, PkmError: see
            :func:`pkm.core.inverse.inverse` (PkmError too when the task's frame cannot
            move relative to its reference: :func:`pkm.core.home.check_moves`).
        """
        return _inverse(self, target, frame, reference, rows, seed, tol=tol)

    def inverse_path(self, targets, frame=None, reference=None, rows=None, seed=None, *, tol: float = 1e-12):
        """Follow targets (N, len(rows)) by continuation, each solve seeded by the
        previous; a :class:`pkm.core.inverse.PathResult` (configurations solved, index
        and reason of the stop). See :func:`pkm.core.inverse.inverse_path`; a task whose
        frame cannot move relative to its reference raises PkmError
        (:func:`pkm.core.home.check_moves`)."""
        return _inverse_path(self, targets, frame, reference, rows, seed, tol=tol)

    def task_coordinates(self, q, frame=None, reference=None, rows=None) -> np.ndarray:
        """Task coordinates of q (m, rad), the map :meth:`inverse` inverts; see
        :func:`pkm.core.inverse.task_coordinates`."""
        from pkm.core.inverse import task_coordinates

        return task_coordinates(self, q, frame, reference, rows)

    def actuated_values(self, q) -> np.ndarray:
        """The actuated coordinates of a full configuration q."""
        return self.check_q(q)[self.actuated_idx_q]

    def frame_position(self, q, frame: str | None = None, reference: str = "world") -> np.ndarray:
        """Position (m) of ``frame`` (default ``robot.task.frame``) in ``reference``
        coordinates at configuration q."""
        q = self.check_q(q)
        fid = self.frame_id(self.task.frame if frame is None else frame)
        rid = None if reference == "world" else self.frame_id(reference)
        b = self.buffers()
        pin.forwardKinematics(self.model, b.data, q)
        p = pin.updateFramePlacement(self.model, b.data, fid).translation.copy()
        if rid is None:
            return p
        M = pin.updateFramePlacement(self.model, b.data, rid)
        return M.rotation.T @ (p - M.translation)

    def __reduce__(self):
        """Pickle (and ``copy.deepcopy``) by rebuilding from the source: the URDF text, the closure
        spec, the package folders and the source name, loaded again by
        :func:`pkm.core.loader.build_from_urdf` into the same class (the Pinocchio model itself is
        not picklable). An equal robot: same model, closures, actuators and design, so the same
        ``forward`` and ``jacobian``.

        Raises:
            PkmError: a robot loaded from MJCF (MuJoCo reads it from its file, with the loader's
                ``actuated``/``free`` arguments): rebuild it with ``pkm.load(path, ...)`` in the
                other process instead.
        """
        if _is_mjcf(self.urdf_xml):
            raise PkmError(
                f"a robot loaded from MJCF ({brief(self.source, 120)}) cannot be pickled; "
                "send its path and load arguments and call pkm.load(path, ...) in the other process"
            )
        return (_rebuild_urdf, (self.urdf_xml, self.source, self.spec, list(self.package_dirs), type(self)))

    def __repr__(self) -> str:
        return (
            f"ClosedLoopRobot({self.name!r}, nq={self.model.nq}, actuated={list(self.actuated)}, "
            f"closures={len(self.constraint_models)}, mobility={self.mobility})"
        )


def _is_mjcf(xml: str) -> bool:
    """True when ``xml``'s root element is ``<mujoco>``."""
    import re

    m = re.match(r"\s*(?:<\?xml[^>]*\?>\s*)?(?:<!--.*?-->\s*|<!DOCTYPE[^>]*>\s*)*<\s*([A-Za-z_][\w.:-]*)", xml, re.S)
    return m is not None and m.group(1) == "mujoco"


def _rebuild_urdf(xml: str, source: str, spec, package_dirs, cls) -> ClosedLoopRobot:
    """The robot :meth:`ClosedLoopRobot.__reduce__` describes (warnings of the first load are not repeated)."""
    import warnings

    from pkm.core.loader import build_from_urdf

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_from_urdf(xml, source, spec, package_dirs or None, robot_class=cls)
