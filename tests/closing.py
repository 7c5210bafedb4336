"""A closed configuration found by the tests' own solver (independent of robot.forward)."""

from __future__ import annotations

import numpy as np


def closed_configuration(robot, actuated, seed=0, tol=1e-12):
    """A configuration closing every loop for these actuated values, by Levenberg-Marquardt on
    the passive coordinates (nq = nv robots), from neutral then random starts.

    Raises:
        AssertionError: no start closed the loops to ``tol``.
    """
    assert robot.model.nq == robot.model.nv, "the tests' solver handles nq = nv robots only"
    rng = np.random.default_rng(seed)
    pv = robot.passive_idx_v
    for k in range(30):
        q = np.zeros(robot.model.nq) if k == 0 else rng.uniform(-np.pi, np.pi, robot.model.nq)
        q[robot.actuated_idx_q] = actuated
        lam = 1e-3
        for _ in range(500):
            r = robot.constraint_residual(q)
            n = np.linalg.norm(r)
            if n < tol:
                return q
            J = robot.constraint_jacobian(q)[:, pv]
            trial = q.copy()
            trial[pv] += np.linalg.solve(J.T @ J + lam * np.eye(pv.size), -J.T @ r)
            if np.linalg.norm(robot.constraint_residual(trial)) < n:
                q, lam = trial, max(lam * 0.3, 1e-12)
            else:
                lam *= 10
                if lam > 1e12:
                    break
    raise AssertionError("the test's solver found no closed configuration")
