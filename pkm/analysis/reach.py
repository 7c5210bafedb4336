"""Is a task point reached? Closed-loop inverse position kinematics, seeded, on one assembly mode.

Used by the workspace measure (:mod:`pkm.analysis.workspace`) to settle the task cells
the forward samples leave undecided near a boundary where the continuation stopped
(a fold of the forward map at a parallel singularity, a branch end): the cell centre
``t`` (m) is reached when a closed configuration q exists with

- the closure residual zero (``robot.constraint_residual``),
- the task frame's position rows (the task's translational rows, in the reference
  frame) equal to ``t``,
- the actuated values within the sampled bounds,

found by damped Gauss-Newton on the full configuration from a seed configuration of a
neighbouring reached cell (actuated coordinates clipped to the bounds, a coordinate
at its bound dropped from the step when the step pushes it out), then **confirmed by
the core**: ``robot.forward`` at those actuated values, seeded with q, must return a
configuration whose frame is at ``t`` (1e-7 m). The solution must also be on the
seed's assembly mode: the sign of det J_c,p (the passive constraint Jacobian on the
constraint rows, when it is square) unchanged and its distance to a parallel
singularity above the singularity threshold. Robots whose configuration space is
not a vector space (free-flyers, quaternion joints) are not searched (None).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pkm.errors import JointLimitError, PkmError, SingularityError, UnreachableError

__all__ = ["Reach"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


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
        self.model, self.data = m, m.createData()
        self.fid = robot.frame_id(frame)
        self.rid = None if reference == "world" else robot.frame_id(reference)
        self.coords = list(coords)
        self.act = np.asarray(robot.actuated_idx_q, dtype=int)
        self.lo, self.hi = np.asarray(lower, float), np.asarray(upper, float)
        self.pas = np.asarray(robot.passive_idx_v, dtype=int)
        rows = getattr(robot, "constraint_rows", None)
        self.crows = np.arange(robot.residual_size) if rows is None else np.asarray(rows, dtype=int)
        self.square = self.pas.size > 0 and self.crows.size == self.pas.size
        self.tol = tol
        self.frame, self.reference = frame, reference
        self.calls = 0

    def position(self, q) -> np.ndarray:
        """Task position rows (m) at q."""
        return self.robot.frame_position(q, self.frame, self.reference)[self.coords]

    def mode(self, q) -> tuple[float, float]:
        """(sign of det J_c,p or 0 when not square, sigma_min/sigma_max of J_c,p) at q."""
        if self.pas.size == 0:
            return 0.0, np.inf
        Jp = self.robot.constraint_jacobian(q)[np.ix_(self.crows, self.pas)]
        s = np.linalg.svd(Jp, compute_uv=False)
        ratio = float(s[-1] / s[0]) if s.size and s[0] > 0 else 0.0
        if self.square:
            return float(np.sign(np.linalg.det(Jp))), ratio
        return 0.0, ratio

    def _task(self, q):
        """(position rows, their Jacobian rows x nv) at q."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        Mf = d.oMf[self.fid]
        Jf = pin.getFrameJacobian(m, d, self.fid, _LWA)
        if self.rid is None:
            return Mf.translation[self.coords], Jf[:3][self.coords]
        Mr = d.oMf[self.rid]
        Jr = pin.getFrameJacobian(m, d, self.rid, _LWA)
        dp = Mf.translation - Mr.translation
        R = Mr.rotation
        Jv = Jf[:3] - Jr[:3] + pin.skew(dp) @ Jr[3:]
        return (R.T @ dp)[self.coords], (R.T @ Jv)[self.coords]

    def solve(self, target, seed, mode_sign: float, max_iter: int = 30):
        """A closed configuration on the seed's mode placing the task rows at ``target``, or None.

        Args:
            target: Task point (m), one value per translational row.
            seed: A closed configuration near the target.
            mode_sign: det J_c,p sign of the assembly mode (0: not checked).
        """
        if not self.ok:
            return None
        self.calls += 1
        rb = self.robot
        q = np.array(seed, float)
        t = np.asarray(target, float)
        lam = 1e-6
        best = np.inf
        stall = 0
        for _ in range(max_iter):
            r_c = rb.constraint_residual(q)[self.crows]
            p, Jt = self._task(q)
            F = np.concatenate([r_c, p - t])
            err = float(np.abs(F).max())
            if err < 1e-11:
                break
            if err < 0.5 * best:
                best, stall = err, 0
            else:
                stall += 1
                if stall >= 3:  # no progress (the target lies beyond the bounds or the mode): not reached
                    return None
            J = np.vstack([rb.constraint_jacobian(q)[self.crows], Jt])
            free = np.ones(J.shape[1], dtype=bool)
            for _pass in range(2):
                Jm = J * free[None, :]
                dq = -Jm.T @ np.linalg.solve(Jm @ Jm.T + lam * np.eye(Jm.shape[0]), F)
                qa = q[self.act] + dq[self.act]
                out = ((qa < self.lo) & (q[self.act] <= self.lo + 1e-12)) | (
                    (qa > self.hi) & (q[self.act] >= self.hi - 1e-12)
                )
                if not out.any():
                    break
                free[self.act[out]] = False
            q = q + dq
            q[self.act] = np.clip(q[self.act], self.lo, self.hi)
        else:
            return None
        a = q[self.act]
        if np.any(a < self.lo - 1e-12) or np.any(a > self.hi + 1e-12):
            return None
        try:
            qc = rb.forward(a, seed=q)
        except (UnreachableError, SingularityError, JointLimitError, PkmError):
            return None
        if float(np.abs(self.position(qc) - t).max()) > 1e-7:
            return None
        sign, ratio = self.mode(qc)
        if ratio <= self.tol or (mode_sign != 0 and sign != mode_sign):
            return None
        return qc
