"""Is a task point reached? Closed-loop inverse position kinematics, seeded, on one assembly mode.

Used by the workspace measure (:mod:`pkm.analysis.workspace`) to settle the task cells
the forward samples leave undecided near a boundary where the continuation stopped
(a fold of the forward map at a parallel singularity, a branch end): the cell centre
``t`` (m) is reached when the core's inverse kinematics (:meth:`robot.inverse
<pkm.core.robot.ClosedLoopRobot.inverse>` on the task's translational rows, seeded
with the configuration of a neighbouring reached cell, which keeps its working and
assembly mode) finds a closed configuration q placing the task frame at ``t`` with

- the actuated values within the sampled bounds (the core checks the joint limits;
  the sampled bounds may be narrower),
- the solution on the seed's assembly mode: the sign of det J_c,p (the passive
  constraint Jacobian on the constraint rows, when it is square) unchanged and its
  distance to a parallel singularity above the singularity threshold.

Robots whose configuration space is not a vector space (free-flyers, quaternion
joints) are not searched (None).
"""

from __future__ import annotations

import numpy as np

from pkm.core.inverse import inverse
from pkm.core.task import AXES, axes_name
from pkm.errors import PkmError

__all__ = ["Reach"]

#: The smallest continuation step (fraction of the segment from the seed's task point) of a cell
#: test's inverse kinematics before it gives up (the core's default, 1/4096, for a solve that must
#: succeed). Measured on the robots of the analysis tests: no cell test
#: the core's default reaches is given up at this step (9323 tests, 1923 failing, by the four
#: tests/test_analysis_*.py files of the Orthoglide, the workspace, the robots and the assisted PKM).
MIN_FRACTION = 1.0 / 16


class Reach:
    """Inverse position kinematics of one task (frame in reference, translational rows) for one robot.

    Args:
        robot: A loaded robot.
        frame: The task frame.
        reference: The frame it is measured in (``"world"`` for the world frame).
        coords: Indices (0, 1, 2 = x, y, z) of the translational task rows.
        lower: Lower actuated bounds (m or rad).
        upper: Upper actuated bounds (m or rad).
        tol: Singularity threshold (sigma ratio of J_c,p).
    """

    def __init__(self, robot, frame: str, reference: str, coords, lower, upper, tol: float = 1e-8):
        self.robot = robot
        m = robot.model
        self.ok = m.nq == m.nv and all(m.joints[j].nq == m.joints[j].nv for j in range(1, m.njoints))
        self.coords = list(coords)
        self.rows = axes_name([AXES[c] for c in self.coords])
        self.act = np.asarray(robot.actuated_idx_q, dtype=int)
        self.lo, self.hi = np.asarray(lower, float), np.asarray(upper, float)
        self.pas = np.asarray(robot.passive_idx_v, dtype=int)
        rows = getattr(robot, "constraint_rows", None)
        self.crows = np.arange(robot.residual_size) if rows is None else np.asarray(rows, dtype=int)
        self.square = self.pas.size > 0 and self.crows.size == self.pas.size
        self._block = np.ix_(self.crows, self.pas)  # J_c,p's rows and columns, indexed once
        self.tol = tol
        self.frame, self.reference = frame, reference
        self.calls = 0
        self.min_fraction = MIN_FRACTION
        #: :meth:`mode` sign of the last configuration :meth:`solve` returned (a seed's sign without
        #: computing it again).
        self.last_sign = 0.0

    def position(self, q) -> np.ndarray:
        """Task position rows (m) at q."""
        return self.robot.frame_position(q, self.frame, self.reference)[self.coords]

    def mode(self, q) -> tuple[float, float]:
        """(sign of det J_c,p or 0 when not square, sigma_min/sigma_max of J_c,p) at q."""
        if self.pas.size == 0:
            return 0.0, np.inf
        Jp = self.robot.constraint_jacobian(q)[self._block]
        s = np.linalg.svd(Jp, compute_uv=False)
        ratio = float(s[-1] / s[0]) if s.size and s[0] > 0 else 0.0
        if self.square:
            return float(np.sign(np.linalg.det(Jp))), ratio
        return 0.0, ratio

    def sign(self, q) -> float:
        """:meth:`mode`'s sign of det J_c,p at q (0 when not square) without its singular values."""
        if self.pas.size == 0 or not self.square:
            return 0.0
        return float(np.sign(np.linalg.det(self.robot.constraint_jacobian(q)[self._block])))

    def solve(self, target, seed, mode_sign: float):
        """A closed configuration on the seed's mode placing the task rows at ``target``, or None.

        Args:
            target: Task point (m), one value per translational row.
            seed: A closed configuration near the target (its mode is kept).
            mode_sign: det J_c,p sign of the assembly mode (0: not checked).
        """
        if not self.ok:
            return None
        self.calls += 1
        try:
            q = inverse(
                self.robot,
                target,
                self.frame,
                self.reference,
                self.rows,
                seed,
                _min_fraction=self.min_fraction,
            )
        except PkmError:  # UnreachableError, SingularityError, JointLimitError: not reached on this mode
            return None
        a = q[self.act]
        if np.any(a < self.lo - 1e-12) or np.any(a > self.hi + 1e-12):
            return None
        sign, ratio = self.mode(q)
        if ratio <= self.tol or (mode_sign != 0 and sign != mode_sign):
            return None
        self.last_sign = sign
        return q
