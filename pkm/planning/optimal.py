"""The ``optimal`` table motion: dynamic programming over rho3, then smoothing.

At stations along the path (at most :data:`MAX_STATIONS`, about 5 mm apart)
and ``levels`` table positions rho3 spanning its limits, the DP picks the
sequence that minimises the worst kappa_op along the path (ties broken by the
summed kappa_op plus a small table-travel penalty), moving between stations
no faster than the velocity limits allow at the programmed feed and by at most
:data:`MAX_STEP_LEVELS` levels per station. The staircase it returns is then
smoothed along the path with a Gaussian of width sigma (the widest of
:data:`SMOOTHING_M` that keeps every node reachable, kappa_op <= kappa_max
and the worst kappa_op within :data:`SMOOTHING_TOLERANCE` of the DP's).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from pkm.errors import PkmError, UnreachableError

__all__ = [
    "MAX_STATIONS",
    "MAX_STEP_LEVELS",
    "SMOOTHING_M",
    "SMOOTHING_TOLERANCE",
    "check_levels",
    "dp_rho3",
    "smooth_rho3",
    "stations",
]

#: most DP stations along the path
MAX_STATIONS = 600
#: most rho3 levels the table may move between two stations
MAX_STEP_LEVELS = 24
#: Gaussian widths tried for the smoothing, m of path (widest first; 0 = the DP's staircase, interpolated)
SMOOTHING_M = (0.05, 0.025, 0.0125, 0.005, 0.0)
#: relative increase of the worst kappa_op the smoothing may cause
SMOOTHING_TOLERANCE = 0.02
_TRAVEL = 1e-3  # kappa units per level moved (tie-breaking only)


def stations(s: np.ndarray, spacing: float = 0.005) -> np.ndarray:
    """Indices of the DP stations among the nodes (first and last included)."""
    L = float(s[-1])
    n = int(min(MAX_STATIONS, max(2, math.ceil(L / spacing) + 1)))
    idx = np.unique(np.searchsorted(s, np.linspace(0.0, L, n)).clip(0, s.size - 1))
    idx[-1] = s.size - 1
    return np.unique(idx)


def dp_rho3(
    evaluate: Callable,
    s: np.ndarray,
    p: np.ndarray,
    cap: np.ndarray,
    lims3,
    vmax,
    kappa_max: float,
    levels: int,
    progress=None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The DP's table positions at the stations.

    Args:
        evaluate: ``evaluate(p (..., 2), rho3 (...))`` -> dict of ``inside``, ``rho`` (..., 2), ``kappa_op``.
        s: Node arc lengths (n,), m.
        p: Node points (n, 2), m.
        cap: Largest path speed at each node (n,), m/s.
        lims3: (lo, hi) of rho3, m.
        vmax: Velocity limits (3,), m/s.
        kappa_max: Largest kappa_op allowed.
        levels: Number of rho3 levels.
        progress: Optional object with ``step(label)``, called 10 times.

    Returns:
        (station node indices, rho3 at the stations (m), kappa_op there).
    """
    lo3, hi3 = lims3
    st = stations(s)
    n = st.size
    M = int(levels) if hi3 > lo3 else 1
    grid = np.linspace(lo3, hi3, M)
    ev = evaluate(np.repeat(p[st][:, None, :], M, 1), np.broadcast_to(grid, (n, M)))
    cost = np.where(ev["inside"] & (ev["kappa_op"] <= kappa_max), ev["kappa_op"], np.inf)
    r1, r2 = ev["rho"][..., 0], ev["rho"][..., 1]
    d3 = grid[1] - grid[0] if M > 1 else 1.0
    best_max, best_sum = cost[0].copy(), cost[0].copy()
    if not np.isfinite(best_max).any():
        raise UnreachableError(
            f"optimal: sample 0 of the path (p = ({p[0, 0]:.6g}, {p[0, 1]:.6g}) m) "
            "is not reachable at any rho3 within kappa_max"
        )
    back = np.zeros((n, M), dtype=np.int32)
    marks = set(np.linspace(0, n - 1, 11).round().astype(int)[1:].tolist())
    for k in range(n - 1):
        a, b = st[k], st[k + 1]
        ds = s[b] - s[a]
        f = float(np.max(cap[a : b + 1]))
        w = min(MAX_STEP_LEVELS, int(math.floor(vmax[2] / f * ds / d3 + 1e-9))) if M > 1 else 0
        new_max, new_sum = np.full(M, np.inf), np.full(M, np.inf)
        arg = np.zeros(M, dtype=np.int32)
        for sh in range(-w, w + 1):
            j = np.arange(max(0, -sh), min(M, M - sh))  # previous level j -> next j + sh
            ok = (np.abs(r1[k + 1, j + sh] - r1[k, j]) <= vmax[0] / f * ds) & (
                np.abs(r2[k + 1, j + sh] - r2[k, j]) <= vmax[1] / f * ds
            )
            cm = np.where(ok, np.maximum(best_max[j], cost[k + 1, j + sh]), np.inf)
            cs = np.where(ok, best_sum[j] + cost[k + 1, j + sh] + _TRAVEL * abs(sh), np.inf)
            with np.errstate(invalid="ignore"):  # inf - inf where both are unreachable
                tie = np.abs(cm - new_max[j + sh]) <= 1e-12
            better = np.isfinite(cm) & ((cm < new_max[j + sh] - 1e-12) | (tie & (cs < new_sum[j + sh])))
            tgt = j[better] + sh
            new_max[tgt], new_sum[tgt], arg[tgt] = cm[better], cs[better], j[better]
        best_max, best_sum = new_max, new_sum
        back[k + 1] = arg
        if not np.isfinite(best_max).any():
            q = p[st[k + 1]]
            raise UnreachableError(
                f"optimal: no table motion reaches sample {st[k + 1]} of the path "
                f"(s = {s[st[k + 1]]:.6g} m, p = ({q[0]:.6g}, {q[1]:.6g}) m) "
                "within the joint and velocity limits"
            )
        if progress is not None and k + 1 in marks:
            progress.step(f"optimal: station {k + 1}/{n - 1}")
    idx = np.empty(n, dtype=np.int64)
    idx[-1] = int(np.lexsort((best_sum, best_max))[0])
    for k in range(n - 1, 0, -1):
        idx[k - 1] = back[k, idx[k]]
    return st, grid[idx], cost[np.arange(n), idx]


def _gauss(y: np.ndarray, s: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing of y (n,) along s (m) with width sigma (m); edges held."""
    if sigma <= 0:
        return y.copy()
    h = float(s[-1] - s[0]) / max(1, s.size - 1)
    # resample on a uniform grid, convolve, and read back at s
    u = np.linspace(s[0], s[-1], s.size)
    yu = np.interp(u, s, y)
    half = int(math.ceil(3 * sigma / h))
    if half < 1:
        return y.copy()
    ker = np.exp(-0.5 * (np.arange(-half, half + 1) * h / sigma) ** 2)
    ker /= ker.sum()
    padded = np.concatenate([np.full(half, yu[0]), yu, np.full(half, yu[-1])])
    return np.interp(s, u, np.convolve(padded, ker, mode="valid"))


def smooth_rho3(
    evaluate: Callable,
    s: np.ndarray,
    p: np.ndarray,
    st: np.ndarray,
    rho3_st: np.ndarray,
    kappa_dp_max: float,
    kappa_max: float,
) -> tuple[np.ndarray, float]:
    """Smoothed table positions at every node (m), and the Gaussian width used (m).

    Raises:
        UnreachableError: not even the interpolated staircase is reachable at every node.
    """
    raw = np.interp(s, s[st], rho3_st)
    for sigma in SMOOTHING_M:
        r3 = _gauss(raw, s, sigma)
        ev = evaluate(p, r3)
        k = ev["kappa_op"]
        ok = ev["inside"] & (k <= kappa_max)
        if ok.all() and k.max() <= kappa_dp_max * (1 + SMOOTHING_TOLERANCE):
            return r3, sigma
        if sigma == 0.0 and ok.all():
            return r3, sigma
    bad = int(np.flatnonzero(~ok)[0])
    raise UnreachableError(
        f"optimal: sample {bad} of the path (s = {s[bad]:.6g} m) is not reachable between "
        "the DP stations; use more levels"
    )


def check_levels(levels) -> int:
    """``levels`` as an int in [3, 20001] (PkmError otherwise)."""
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or not 3 <= levels <= 20001:
        raise PkmError(f"levels must be an integer in [3, 20001], got {levels!r}"[:120])
    return int(levels)
