"""Conditioning of the task Jacobian over sampled configurations.

kappa = sigma_max / sigma_min of the task Jacobian J (rows x n_actuated, from
``robot.jacobian``), inf where J has lost rank or does not exist (parallel
singularity). The global conditioning index GCI is the mean of 1/kappa over
the workspace, weighted by the task-space area of each sample's cell when J is
square (|det J| times the actuated cell volume) and by the actuated cell
volume otherwise. The best-conditioned configuration is refined from the best
sample by a bounded Nelder-Mead search on kappa (scipy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkm.core.task import Task
from pkm.errors import JointLimitError, PkmError, SingularityError, UnreachableError

__all__ = ["Best", "Jacobians", "gci", "kappa_of", "refine_best", "task_jacobian", "task_jacobians"]


def task_jacobian(robot, q, task: Task) -> np.ndarray:
    """``robot.jacobian`` on the task's rows (in the task's order), angular rows scaled by its length."""
    return task.scale(robot.jacobian(q, frame=task.frame, reference=task.reference, rows=task.rows))


@dataclass(frozen=True)
class Jacobians:
    """Task Jacobians of many samples.

    Attributes:
        J: ``(N, rows, n_actuated)``; nan where not evaluated or not existing.
        parallel: ``(N,)`` True where ``robot.jacobian`` raised a parallel SingularityError.
        evaluated: ``(N,)`` True where J was evaluated (the solved samples).
    """

    J: np.ndarray
    parallel: np.ndarray
    evaluated: np.ndarray


def _batch(robot, Q, frame, reference, rows: str):
    """The core's batch Jacobians when no configuration is singular, else None."""
    from pkm.core.jacobian import closed_loop_jacobians

    if type(robot).jacobian is not _robot_jacobian():
        return None  # a robot class of its own: use its jacobian
    try:
        return closed_loop_jacobians(robot, Q, frame=frame, reference=reference, rows=rows)
    except SingularityError:
        return None  # classify one by one


def _robot_jacobian():
    from pkm.core.robot import ClosedLoopRobot

    return ClosedLoopRobot.jacobian


def task_jacobians(robot, Q: np.ndarray, mask: np.ndarray, task: Task) -> Jacobians:
    """The task Jacobian (:func:`task_jacobian`) at every configuration ``Q[mask]``; a parallel
    singularity is recorded, not raised.

    Uses the core's batch path (``pkm.core.jacobian.closed_loop_jacobians``, the
    same Jacobian vectorised) when no configuration is singular.

    Raises:
        PkmError: unknown frame or reference (from the core).
    """
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        raise UnreachableError(f"{robot.name}: no closed configuration to evaluate")
    frame, reference, rows = task.frame, task.reference, task.rows
    batch = _batch(robot, Q[idx], frame, reference, rows)
    if batch is not None:
        J = np.full((Q.shape[0], len(task.axes), batch.shape[2]), np.nan)
        J[idx] = task.scale(batch)
        ev = np.zeros(Q.shape[0], dtype=bool)
        ev[idx] = True
        return Jacobians(J, np.zeros(Q.shape[0], dtype=bool), ev)
    par = np.zeros(Q.shape[0], dtype=bool)
    J = np.full((Q.shape[0], len(task.axes), len(robot.actuated)), np.nan)
    jac = robot.jacobian
    for k in idx:  # the first call validates frame/reference (errors propagate)
        try:
            J[k] = task.scale(jac(Q[k], frame=frame, reference=reference, rows=rows))
        except SingularityError:
            par[k] = True
    ev = np.zeros(Q.shape[0], dtype=bool)
    ev[idx] = True
    return Jacobians(J, par, ev)


def kappa_of(J: np.ndarray) -> np.ndarray:
    """Condition numbers of a stack ``(..., m, n)`` (SVD): nan for nan entries, inf where rank is lost
    numerically (sigma_min <= max(m, n) * eps * sigma_max, numpy's matrix_rank threshold)."""
    J = np.asarray(J, float)
    finite = np.isfinite(J).all(axis=(-2, -1))
    s = np.linalg.svd(np.where(finite[..., None, None], J, 0.0), compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = s[..., 0] / s[..., -1]
    k = np.where(s[..., -1] <= max(J.shape[-2:]) * np.finfo(float).eps * s[..., 0], np.inf, k)
    return np.where(finite, k, np.nan)


def gci(kappa: np.ndarray, weights: np.ndarray) -> float:
    """Global conditioning index: sum(w / kappa) / sum(w) over samples with finite weight.

    Samples with kappa = inf contribute 0 (1/kappa = 0); nan samples are left out.

    Raises:
        PkmError: no sample with a positive weight.
    """
    kappa = np.asarray(kappa, float)
    w = np.asarray(weights, float)
    ok = ~np.isnan(kappa) & np.isfinite(w) & (w >= 0)
    tot = float(np.sum(w[ok]))
    if not tot > 0:
        raise PkmError("no sample with a positive weight: the GCI is undefined")
    inv = np.where(np.isinf(kappa[ok]), 0.0, 1.0 / np.where(np.isinf(kappa[ok]), 1.0, kappa[ok]))
    return float(np.sum(w[ok] * inv) / tot)


@dataclass(frozen=True)
class Best:
    """The best-conditioned configuration.

    Attributes:
        actuated: Actuated values (m or rad).
        q: Full configuration.
        kappa: Its condition number.
        sample_kappa: kappa of the best grid sample the search started from.
        evaluations: Objective evaluations of the search.
    """

    actuated: np.ndarray
    q: np.ndarray
    kappa: float
    sample_kappa: float
    evaluations: int


def refine_best(
    robot,
    q0: np.ndarray,
    lower,
    upper,
    task: Task,
    xatol: float = 1e-10,
    maxiter: int | None = None,
) -> Best:
    """Minimise kappa of the task Jacobian over the actuated values within [lower, upper] from the
    closed configuration q0.

    Each evaluation closes the loops with ``robot.forward`` seeded by the
    best configuration found so far (so the assembly mode of q0 is kept);
    configurations that do not close or are singular count as kappa = inf.
    Bounded Nelder-Mead (kappa has a kink at kappa = 1, no gradient there).
    """
    from scipy.optimize import minimize

    model = robot.model
    act_q = np.array([model.joints[model.getJointId(n)].idx_q for n in robot.actuated])
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    a0 = np.asarray(q0, float)[act_q]
    state = {"q": np.asarray(q0, float).copy(), "k": np.inf}

    def k_at(a):
        try:
            q = robot.forward(np.clip(a, lower, upper), seed=state["q"])
            k = float(kappa_of(task_jacobian(robot, q, task)))
        except (UnreachableError, SingularityError, JointLimitError):
            return np.inf, None
        return k, q

    k0, _ = k_at(a0)
    state["k"] = k0

    def f(a):
        k, q = k_at(a)
        if q is not None and k < state["k"]:
            state["k"], state["q"] = k, q
        return k if np.isfinite(k) else 1e30

    span = upper - lower
    simplex = [a0]
    for i in range(a0.size):  # initial simplex: 2 % of each axis, pointing inwards
        v = a0.copy()
        d = 0.02 * span[i]
        v[i] = v[i] + d if v[i] + d <= upper[i] else v[i] - d
        simplex.append(v)
    res = minimize(
        f,
        a0,
        method="Nelder-Mead",
        bounds=list(zip(lower, upper, strict=False)),
        options={
            "xatol": xatol,
            "fatol": 1e-14,
            "initial_simplex": np.array(simplex),
            "maxiter": maxiter or 400 * a0.size,
            "maxfev": maxiter or 600 * a0.size,
        },
    )
    q = state["q"]
    return Best(q[act_q].copy(), q.copy(), float(state["k"]), float(k0), int(res.nfev))
