"""The closed-loop robot: an immutable Pinocchio model plus its loop closures.

Follows Pinocchio's model/data split: a :class:`ClosedLoopRobot` holds the
``pin.Model`` and the constraint models and never changes after loading; the
``pin.Data`` work buffers are created per thread (see :meth:`buffers`), so one
robot can be used from several threads.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from pkm.core.sidecar import ClosureSpec
from pkm.errors import JointLimitError, PkmError

__all__ = ["Buffers", "ClosedLoopRobot"]

#: Entries below this (in any of the sampled configurations) mark structurally
#: zero constraint rows, e.g. the z row of a planar point closure.
_ZERO_ROW_TOL = 1e-12
#: Relative singular-value threshold of the rank tests (mobility, singularities).
RANK_RTOL = 1e-8


@dataclass
class Buffers:
    """Per-thread Pinocchio work buffers of one robot."""

    data: pin.Data
    constraint_datas: tuple
    plans: dict = field(default_factory=dict)


class ClosedLoopRobot:
    """A robot with loop closures, loaded by :func:`pkm.load`.

    Attributes:
        name: Robot name (from the URDF).
        model: The ``pin.Model`` of the open-chain tree (treat as read-only).
        constraint_models: Pinocchio constraint models of the closures.
        spec: The parsed closure sidecar (None for a serial robot).
        actuated: Actuated joint names, in sidecar order (rho1, rho2, rho3 for
            the paper's machine).
        lower, upper: Limits of the actuated joints (m or rad); a joint whose
            URDF limits are equal (often 0 = 0 for "none") is unlimited.
        mobility: Degrees of freedom of the closed-loop mechanism, nv minus
            the generic rank of the constraint Jacobian.
        design: A machine description set by a layer above the core (the paper's
            :class:`pkm.paper.robot.PaperRobot` sets its Design); None here.
        urdf_xml: The URDF text the model was built from.
        package_dirs: Mesh search folders given to the loader.
    """

    #: Set by subclasses of layers above the core (see ``pkm.paper.robot``).
    design = None

    def __init__(self, model: pin.Model, constraint_models, spec: ClosureSpec | None,
                 urdf_xml: str, package_dirs=None, source: str = "<xml>"):
        self.model = model
        self.constraint_models = tuple(constraint_models)
        self.spec = spec
        self.name = model.name
        self.urdf_xml = urdf_xml
        self.package_dirs = list(package_dirs or [])
        self.source = source
        if spec is None:
            self.actuated = tuple(
                model.names[j] for j in range(1, model.njoints) if model.joints[j].nv > 0
            )
        else:
            self.actuated = spec.actuated
        ids = [model.getJointId(n) for n in self.actuated]
        self.actuated_idx_q = np.array([model.joints[j].idx_q for j in ids], dtype=int)
        self.actuated_idx_v = np.array([model.joints[j].idx_v for j in ids], dtype=int)
        act = set(self.actuated_idx_v.tolist())
        self.passive_idx_v = np.array([i for i in range(model.nv) if i not in act], dtype=int)
        self._passive_list = self.passive_idx_v.tolist()
        self._actuated_list = self.actuated_idx_v.tolist()
        self.lower = model.lowerPositionLimit[self.actuated_idx_q].copy()
        self.upper = model.upperPositionLimit[self.actuated_idx_q].copy()
        # URDFs often write lower = upper = 0 for "no limits": treat as unlimited
        free = self.lower == self.upper
        self.lower[free], self.upper[free] = -np.inf, np.inf
        #: True when every joint has nq = nv = 1 (q and v coordinates coincide)
        self.euclidean = model.nq == model.nv and all(
            model.joints[j].nq == 1 for j in range(1, model.njoints)
        )
        self._local = threading.local()
        self.constraint_rows, rank = self._structure()
        rows = self.constraint_rows
        contiguous = rows.size > 0 and np.array_equal(rows, np.arange(rows[0], rows[0] + rows.size))
        self._row_sel = slice(int(rows[0]), int(rows[0]) + rows.size) if contiguous else rows
        self.residual_size = sum(cm.residualSize() for cm in self.constraint_models)
        self.mobility = model.nv - rank
        for a in (self.actuated_idx_q, self.actuated_idx_v, self.passive_idx_v, self.lower, self.upper,
                  self.constraint_rows):
            a.setflags(write=False)

    # -- buffers -----------------------------------------------------------------
    def buffers(self) -> Buffers:
        """This thread's work buffers (created on first use)."""
        b = getattr(self._local, "buffers", None)
        if b is None:
            b = Buffers(self.model.createData(), tuple(cm.createData() for cm in self.constraint_models))
            self._local.buffers = b
        return b

    # -- constraint evaluation -----------------------------------------------------
    def constraint_residual(self, q: np.ndarray, buffers: Buffers | None = None) -> np.ndarray:
        """Stacked closure residuals at q (m for '3d', m and rad for '6d')."""
        b = buffers or self.buffers()
        pin.forwardKinematics(self.model, b.data, q)
        parts = []
        for cm, cd in zip(self.constraint_models, b.constraint_datas):
            cm.calc(self.model, b.data, cd)
            parts.append(np.asarray(cd.constraint_position_error).copy())
        return np.concatenate(parts) if parts else np.zeros(0)

    def constraint_jacobian(self, q: np.ndarray, buffers: Buffers | None = None) -> np.ndarray:
        """Stacked constraint Jacobian at q, shape (residual_size, nv).

        Runs ``computeJointJacobians`` and each constraint's ``calc`` first (a
        Jacobian taken without ``calc`` is silently stale).
        """
        b = buffers or self.buffers()
        pin.computeJointJacobians(self.model, b.data, q)
        parts = []
        for cm, cd in zip(self.constraint_models, b.constraint_datas):
            cm.calc(self.model, b.data, cd)
            parts.append(pin.getConstraintJacobian(self.model, b.data, cm, cd))
        return np.vstack(parts) if parts else np.zeros((0, self.model.nv))

    def _sample_configurations(self, n: int = 3) -> list[np.ndarray]:
        rng = np.random.default_rng(12345)
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        out = []
        for _ in range(n):
            q = pin.neutral(self.model)
            for j in range(1, self.model.njoints):
                jm = self.model.joints[j]
                if jm.nq == 1:
                    a, b_ = lo[jm.idx_q], hi[jm.idx_q]
                    a = a if math.isfinite(a) and a > -10 else -1.0
                    b_ = b_ if math.isfinite(b_) and b_ < 10 else 1.0
                    q[jm.idx_q] = rng.uniform(a, b_)
            out.append(pin.normalize(self.model, q))
        return out

    def _structure(self) -> tuple[np.ndarray, int]:
        """Structurally nonzero constraint rows and the generic rank of the constraint
        Jacobian, from one set of sampled (not closed) configurations."""
        if not self.constraint_models:
            return np.zeros(0, dtype=int), 0
        Js = [self.constraint_jacobian(q) for q in self._sample_configurations()]
        rows = np.flatnonzero(sum(np.abs(J).max(axis=1) for J in Js) > _ZERO_ROW_TOL)
        rank = 0
        for J in Js:
            sv = np.linalg.svd(J[rows], compute_uv=False)
            rank = max(rank, int(np.sum(sv > RANK_RTOL * max(sv[0], 1.0))) if sv.size else 0)
        return rows, rank

    # -- validation --------------------------------------------------------------
    def check_actuated(self, values) -> np.ndarray:
        """Validated copy of actuated values (m or rad), in sidecar order.

        Raises:
            PkmError: wrong length or non-finite values.
            JointLimitError: a value outside its joint limits (names the joint).
        """
        try:
            a = np.array(values, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise PkmError(f"actuated values must be numbers, got {values!r}") from None
        if a.size != len(self.actuated):
            raise PkmError(
                f"expected {len(self.actuated)} actuated values ({', '.join(self.actuated)}), got {a.size}"
            )
        for name, v, lo, hi in zip(self.actuated, a, self.lower, self.upper):
            if not math.isfinite(v):
                raise PkmError(f"joint '{name}': value {v} is not finite")
            if v < lo - 1e-12 or v > hi + 1e-12:
                raise JointLimitError(name, float(v), float(lo), float(hi))
        return a

    def check_q(self, q) -> np.ndarray:
        """Validated copy of a full configuration (Pinocchio order, nq entries)."""
        if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (self.model.nq,):
            if not np.isfinite(q).all():
                raise PkmError(f"configuration has non-finite entries: {q}")
            return q.copy()
        try:
            q = np.array(q, dtype=float)
        except (TypeError, ValueError):
            raise PkmError(f"configuration must be numbers, got {q!r}") from None
        if q.shape != (self.model.nq,):
            raise PkmError(f"configuration must have nq = {self.model.nq} entries, got shape {q.shape}")
        if not np.isfinite(q).all():
            raise PkmError(f"configuration has non-finite entries: {q}")
        return q

    def frame_id(self, frame: str) -> int:
        """Id of a frame, or :class:`PkmError` naming it and the frames there are."""
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            names = sorted({f.name for f in self.model.frames})
            raise PkmError(f"unknown frame {frame!r}; frames: {', '.join(names)}")
        try:
            return self.model.getFrameId(frame)
        except ValueError:  # several frames of that name (a link and a joint, say)
            same = [i for i, f in enumerate(self.model.frames) if f.name == frame]
            return next((i for i in same if self.model.frames[i].type == pin.FrameType.BODY), same[0])

    # -- kinematics (delegates) ------------------------------------------------------
    def default_seed(self, actuated) -> np.ndarray:
        """The seed configuration used when ``forward`` gets none.

        For the paper's machine: its analytic working-mode configuration
        (PAPER.md section 2); otherwise the neutral configuration.
        """
        from pkm.core.forward import default_seed

        return default_seed(self, self.check_actuated(actuated))

    def forward(self, actuated_values, seed=None, *, tol: float = 1e-12, max_iter: int = 50) -> np.ndarray:
        """Closed-loop forward kinematics (generic Newton on the closure residual).

        Args:
            actuated_values: Actuated joint values, m or rad, in ``actuated`` order.
            seed: Full configuration (Pinocchio order) selecting the assembly
                mode; default :meth:`default_seed`.
            tol: Residual norm to reach, m (<= 1e-10 is guaranteed).
            max_iter: Newton iterations before giving up.

        Returns:
            The full configuration q (nq,), closures satisfied to ``tol``.

        Raises:
            JointLimitError, UnreachableError, PkmError.
        """
        from pkm.core.forward import solve_closure

        return solve_closure(self, actuated_values, seed=seed, tol=tol, max_iter=max_iter)

    def jacobian(self, q, frame: str = "tool", reference: str = "table", rows: str = "xy") -> np.ndarray:
        """Closed-loop Jacobian: velocity of ``frame`` relative to ``reference`` per actuated rate.

        For the paper's machine with the defaults this is J_op (eq. 13), in the
        table frame, m/s per m/s. See :func:`pkm.core.jacobian.closed_loop_jacobian`.
        """
        from pkm.core.jacobian import closed_loop_jacobian

        return closed_loop_jacobian(self, q, frame=frame, reference=reference, rows=rows)

    def actuated_values(self, q) -> np.ndarray:
        """The actuated coordinates of a full configuration q."""
        return self.check_q(q)[self.actuated_idx_q]

    def frame_position(self, q, frame: str = "tool", reference: str = "world") -> np.ndarray:
        """Position (m) of ``frame`` in ``reference`` coordinates at configuration q."""
        q = self.check_q(q)
        fid = self.frame_id(frame)
        rid = None if reference == "world" else self.frame_id(reference)
        b = self.buffers()
        pin.forwardKinematics(self.model, b.data, q)
        p = pin.updateFramePlacement(self.model, b.data, fid).translation.copy()
        if rid is None:
            return p
        M = pin.updateFramePlacement(self.model, b.data, rid)
        return M.rotation.T @ (p - M.translation)

    def __repr__(self) -> str:
        return (
            f"ClosedLoopRobot({self.name!r}, nq={self.model.nq}, actuated={list(self.actuated)}, "
            f"closures={len(self.constraint_models)}, mobility={self.mobility})"
        )
