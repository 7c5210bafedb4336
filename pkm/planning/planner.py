"""Cooperative machining: follow a tool path on the workpiece with the table relocating it.

For every sample p_k of the path (table frame T, m) the tool must be at p_k
relative to the table; the table position rho3 is the free coordinate and the
sliders follow from the working-mode inverse kinematics,
``C = R_T p_k + rho3 r3``, ``rho_{1,2} = IK(C)``, so every plan reproduces the
path exactly. The strategies choose rho3(t):

- ``fixed``: the table stays at ``rho3_start`` (fails when the path leaves W_o);
- ``least_norm``: rho3 integrated from the least-norm rates J^+ p_dot (eq. 7, z = 0);
- ``gradient``: eq. (7) with z = -gain grad kappa_op (null-space steering toward
  lower kappa_op, plus a push away from the rho3 limits);
- ``optimal``: dynamic programming over a discretised rho3 per sample that
  minimises the worst kappa_op along the path (ties broken by the integrated
  kappa_op), within the joint and velocity limits.

Every plan is checked: joint limits, velocity limits (rates by central
differences), working mode, and ``kappa_op <= kappa_max`` (away from
singularities). A path no plan can follow raises :class:`UnreachableError`
naming the first failing sample and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pkm.paper.batch import kappa_points
from pkm.paper.closed_form import J_op
from pkm.paper.design import Design
from pkm.errors import PkmError, UnreachableError
from pkm.paper.frames import slider_axes_world, table_rotation
from pkm.planning.toolpath import ToolPath

__all__ = ["STRATEGIES", "Plan", "plan", "plan_all", "velocity_limits"]

STRATEGIES = ("fixed", "least_norm", "gradient", "optimal")
_RHO_P = np.array([0.5, 0.5, 0.5])


@dataclass
class Plan:
    """A planned actuator trajectory.

    Attributes:
        strategy: Its name.
        t: Times (s).
        points: Path samples on the table (n, 2), m.
        rho: Actuator positions (n, 3), m.
        rho_dot: Actuator rates (n, 3), m/s (central differences).
        kappa_op: Condition number of J_op per sample.
        summary: max/mean kappa_op, table travel (m), peak speeds (m/s), worst
            velocity-error amplification (PAPER.md section 8 ratio, max over directions).
    """

    strategy: str
    t: np.ndarray
    points: np.ndarray
    rho: np.ndarray
    rho_dot: np.ndarray
    kappa_op: np.ndarray
    summary: dict = field(default_factory=dict)


def _world(design: Design, p: np.ndarray, rho3: np.ndarray) -> np.ndarray:
    r3 = slider_axes_world(design)[2]
    return p @ table_rotation(design).T + rho3[..., None] * r3


def _eval(design: Design, p: np.ndarray, rho3: np.ndarray) -> dict:
    """IK and kappa for samples p (..., 2) at table positions rho3 (...)."""
    ev = kappa_points(design, _world(design, p, rho3))
    lo3, hi3 = design.rho_limits[2]
    ev["inside"] = ev["inside"] & (rho3 >= lo3 - 1e-12) & (rho3 <= hi3 + 1e-12)
    return ev


def _J(design: Design, rho: np.ndarray, C: np.ndarray) -> np.ndarray:
    from pkm.paper.analytic import gammas

    g2, g3 = gammas(design, rho[..., 0], rho[..., 1], C)
    return J_op(design.gamma1, g2, g3, strict=False)


def _why(design, p, rho3) -> str:
    """Why sample p cannot be reached at table position rho3 (m)."""
    lo3, hi3 = design.rho_limits[2]
    if not lo3 - 1e-12 <= rho3 <= hi3 + 1e-12:
        return f"rho3 = {rho3:.6g} m is outside its limits [{lo3:g}, {hi3:g}]"
    C = _world(design, p[None], np.array([rho3]))[0]
    from pkm.paper.analytic import inverse_rho

    rho = inverse_rho(design, C, strict=False)
    if not np.all(np.isfinite(rho)):
        return "the point is out of the Orthoglide's reach (farther than L from a slider axis)"
    for i, (lo, hi) in enumerate(design.rho_limits[:2]):
        if not lo <= rho[i] <= hi:
            return f"rho{i + 1} would be {rho[i]:.6g} m, outside [{lo:g}, {hi:g}]"
    return "the working mode is lost (sin(gamma2 + gamma3) <= 0)"


def _finish(design, strategy, t, p, rho3, vmax, kappa_max) -> Plan:
    ev = _eval(design, p, rho3)
    bad = np.flatnonzero(~ev["inside"])
    if bad.size:
        k = int(bad[0])
        raise UnreachableError(f"{strategy}: sample {k} (t = {t[k]:.4g} s, p = ({p[k, 0]:.6g}, {p[k, 1]:.6g}) m): "
                               + _why(design, p[k], rho3[k]))
    kap = ev["kappa_op"]
    bad = np.flatnonzero(~(kap <= kappa_max))
    if bad.size:
        k = int(bad[0])
        raise UnreachableError(f"{strategy}: sample {k} (t = {t[k]:.4g} s) is too close to a singularity "
                               f"(kappa_op = {kap[k]:.4g} > {kappa_max:g})")
    rho = np.concatenate([ev["rho"], rho3[:, None]], -1)
    rho_dot = np.gradient(rho, t, axis=0) if t.size > 1 else np.zeros_like(rho)
    over = np.abs(rho_dot) > np.asarray(vmax) * (1 + 1e-9)
    if over.any():
        k, i = (int(v) for v in np.argwhere(over)[0])
        raise UnreachableError(f"{strategy}: sample {k} (t = {t[k]:.4g} s): rho{i + 1}_dot = {rho_dot[k, i]:.4g} m/s "
                               f"exceeds its velocity limit {vmax[i]:g} m/s")
    C = _world(design, p, rho3)
    J = _J(design, rho, C)
    s = np.linalg.svd(J, compute_uv=False)
    # section 8: ratio of relative errors, worst direction: |J rho_p| / (|rho_p| sigma_min)
    amp = np.linalg.norm(J @ _RHO_P, axis=-1) / (np.linalg.norm(_RHO_P) * s[:, -1])
    summary = {
        "strategy": strategy,
        "samples": int(t.size),
        "duration_s": float(t[-1]),
        "kappa_op_max": float(kap.max()),
        "kappa_op_mean": float(kap.mean()),
        "table_travel_m": float(np.abs(np.diff(rho3)).sum()),
        "peak_speed_m_s": [float(v) for v in np.abs(rho_dot).max(axis=0)],
        "worst_error_amplification": float(amp.max()),
    }
    return Plan(strategy, t, p, rho, rho_dot, kap, summary)


def _start_rho3(design, p0, rho3_start):
    if rho3_start is not None:
        return float(rho3_start)
    lo3, hi3 = design.rho_limits[2]
    cand = np.linspace(lo3, hi3, 401)
    ev = _eval(design, np.broadcast_to(p0, (cand.size, 2)), cand)
    k = np.where(ev["inside"], ev["kappa_op"], np.inf)
    if not np.isfinite(k).any():
        raise UnreachableError(f"sample 0 (p = ({p0[0]:.6g}, {p0[1]:.6g}) m) is not reachable at any rho3")
    return float(cand[int(np.argmin(k))])


def _integrate(design, strategy, t, p, rho3_0, gain):
    """rho3(t) from eq. (7): least norm (gain 0) or null-space gradient steering."""
    lo3, hi3 = design.rho_limits[2]
    rho3 = np.empty(t.size)
    rho3[0] = rho3_0
    for k in range(t.size - 1):
        dt = t[k + 1] - t[k]
        ev = _eval(design, p[k:k + 1], rho3[k:k + 1])
        if not ev["inside"][0]:
            raise UnreachableError(f"{strategy}: sample {k} (t = {t[k]:.4g} s, p = ({p[k, 0]:.6g}, {p[k, 1]:.6g}) m): "
                                   + _why(design, p[k], rho3[k]))
        rho = np.append(ev["rho"][0], rho3[k])
        C = _world(design, p[k:k + 1], rho3[k:k + 1])[0]
        J = _J(design, rho, C)
        Jp = np.linalg.pinv(J)
        v = (p[k + 1] - p[k]) / dt
        rate = Jp @ v
        if gain:
            z = np.zeros(3)
            h = 1e-6
            for i in range(3):
                e = np.zeros(3)
                e[i] = h
                kp = _kappa_at(design, rho + e)
                km = _kappa_at(design, rho - e)
                z[i] = -(kp - km) / (2 * h)
            mid, half = 0.5 * (lo3 + hi3), 0.5 * (hi3 - lo3)
            if half > 0:
                z[2] += -4.0 * (rho3[k] - mid) / half**2
            rate = rate + gain * (np.eye(3) - Jp @ J) @ z
        rho3[k + 1] = rho3[k] + dt * rate[2]
    return rho3


def _kappa_at(design, rho):
    from pkm.paper.analytic import forward_c

    C = forward_c(design, rho[0], rho[1], strict=False)
    if not np.all(np.isfinite(C)):
        return np.inf
    from pkm.paper.batch import kappa_2rows

    return float(kappa_2rows(_J(design, rho, C)[None])[0])


def _optimal(design, t, p, vmax, kappa_max, levels):
    lo3, hi3 = design.rho_limits[2]
    n = t.size
    dtmin = float(np.min(np.diff(t))) if n > 1 else 1.0
    # grid fine enough that the table can move at least a few cells per step
    M = int(min(levels, max(21, math.ceil((hi3 - lo3) / (vmax[2] * dtmin / 4)) + 1))) if hi3 > lo3 else 1
    grid = np.linspace(lo3, hi3, M)
    ev = _eval(design, np.repeat(p[:, None, :], M, 1), np.broadcast_to(grid, (n, M)))
    cost = np.where(ev["inside"] & (ev["kappa_op"] <= kappa_max), ev["kappa_op"], np.inf)
    r1, r2 = ev["rho"][..., 0], ev["rho"][..., 1]
    d3 = grid[1] - grid[0] if M > 1 else 1.0
    best_max = cost[0].copy()
    best_sum = cost[0].copy()
    back = np.zeros((n, M), dtype=np.int32)
    for k in range(n - 1):
        dt = t[k + 1] - t[k]
        w = int(math.floor(vmax[2] * dt / d3 + 1e-9)) if M > 1 else 0
        new_max = np.full(M, np.inf)
        new_sum = np.full(M, np.inf)
        arg = np.zeros(M, dtype=np.int32)
        for s in range(-w, w + 1):
            j = np.arange(max(0, -s), min(M, M - s))  # previous index j -> next j + s
            ok = (np.abs(r1[k + 1, j + s] - r1[k, j]) <= vmax[0] * dt) & (np.abs(r2[k + 1, j + s] - r2[k, j]) <= vmax[1] * dt)
            cm = np.where(ok, np.maximum(best_max[j], cost[k + 1, j + s]), np.inf)
            cs = np.where(ok, best_sum[j] + cost[k + 1, j + s], np.inf)
            with np.errstate(invalid="ignore"):  # inf - inf where both are unreachable
                tie = np.abs(cm - new_max[j + s]) <= 1e-12
            better = np.isfinite(cm) & ((cm < new_max[j + s] - 1e-12) | (tie & (cs < new_sum[j + s])))
            tgt = j[better] + s
            new_max[tgt], new_sum[tgt], arg[tgt] = cm[better], cs[better], j[better]
        best_max, best_sum = new_max, new_sum
        back[k + 1] = arg
        if not np.isfinite(best_max).any():
            raise UnreachableError(f"optimal: no table motion reaches sample {k + 1} (t = {t[k + 1]:.4g} s, "
                                   f"p = ({p[k + 1, 0]:.6g}, {p[k + 1, 1]:.6g}) m) within the joint and velocity limits")
    j = int(np.lexsort((best_sum, best_max))[0])
    if not np.isfinite(best_max[j]):
        raise UnreachableError("optimal: the path cannot be followed within the limits")
    idx = np.empty(n, dtype=np.int64)
    idx[-1] = j
    for k in range(n - 1, 0, -1):
        idx[k - 1] = back[k, idx[k]]
    return grid[idx]


def velocity_limits(design: Design) -> np.ndarray:
    """The actuators' velocity limits (m/s) written in the design's URDF (rho1, rho2, rho3)."""
    from pkm.describe.description import describe

    lim = {j.name: j.limits[3] for j in describe(design).joints if j.limits is not None}
    return np.array([lim["rho1"], lim["rho2"], lim["rho3"]], float)


def plan(design: Design, path: ToolPath, strategy: str = "optimal", feed: float = 0.02, dt: float = 0.05,
         vmax=None, rho3_start=None, kappa_max: float = 100.0, gain: float = 0.05, levels: int = 401,
         rapid: float | None = None) -> Plan:
    """Plan actuator trajectories that follow ``path`` (table frame) at ``feed``.

    Args:
        design: The machine's design (with its table).
        path: The tool path on the workpiece, m.
        strategy: One of :data:`STRATEGIES`.
        feed: Default feed, m/s (segments may carry their own).
        dt: Sampling period, s.
        vmax: Actuator velocity limits (3,), m/s; default the design's URDF
            velocity limits (:func:`velocity_limits`: 2, 2 and 1 m/s).
        rho3_start: Initial (and, for ``fixed``, constant) table position, m;
            default the best-conditioned one at the first sample (0 for fixed).
        kappa_max: Largest kappa_op allowed (distance from singularities).
        gain: Null-space gain of ``gradient``, (m/s) per unit gradient.
        levels: Largest number of rho3 levels of ``optimal``.
        rapid: Speed of G0 moves (m/s).

    Raises:
        UnreachableError: the strategy cannot follow the path (first failing
            sample named); PkmError for bad arguments.
    """
    if strategy not in STRATEGIES:
        raise PkmError(f"strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    if not design.table:
        raise PkmError("planning needs the table (rho3): the design has none")
    vmax = velocity_limits(design) if vmax is None else np.array(vmax, float)
    if vmax.shape != (3,) or not np.all(vmax > 0) or not np.all(np.isfinite(vmax)):
        raise PkmError(f"vmax must be three positive speeds in m/s, got {vmax}")
    t, p = path.sample(feed, dt, rapid)
    if strategy == "fixed":
        rho3 = np.full(t.size, 0.0 if rho3_start is None else float(rho3_start))
    elif strategy in ("least_norm", "gradient"):
        rho3 = _integrate(design, strategy, t, p, _start_rho3(design, p[0], rho3_start),
                          gain if strategy == "gradient" else 0.0)
    else:
        rho3 = _optimal(design, t, p, vmax, kappa_max, levels)
    return _finish(design, strategy, t, p, rho3, vmax, kappa_max)


def plan_all(design: Design, path: ToolPath, **kwargs) -> dict:
    """Every strategy on the same path: ``{name: Plan or UnreachableError}``."""
    out = {}
    for s in STRATEGIES:
        try:
            out[s] = plan(design, path, s, **kwargs)
        except UnreachableError as exc:
            out[s] = exc
    return out
