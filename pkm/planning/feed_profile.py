"""Feed profile along a fixed actuator path: the fastest timing within velocity and acceleration limits.

The actuator path ``rho(s)`` (m) is given at nodes of arc length ``s`` (m) along
the tool path. With ``x = s_dot**2`` and ``u = s_ddot`` the actuator rates and
accelerations are ``rho' s_dot`` and ``rho' u + rho'' x``, so the limits are
linear in (x, u) at every node (the classic time-optimal path parameterisation):

- feed: ``x <= f(s)**2`` (the programmed feed or the rapid speed, m/s);
- velocity: ``x <= (vmax_i / |rho_i'|)**2``;
- acceleration: ``-amax_i <= rho_i' u + rho_i'' x <= amax_i``;
- corners (a jump of ``rho'`` where the path's tangent turns): the speed at
  which the jump makes at most half the acceleration limit over one sampling
  period ``dt``: ``s_dot <= amax_i dt / (2 |jump_i|)``;
- the path starts and ends at rest.

A backward pass (decelerating into every cap) and a forward pass
(accelerating as hard as allowed) give ``x`` at the nodes, with constant
``u`` between nodes, from which :func:`node_times` and :func:`s_at` sample
``s(t)``.
"""

from __future__ import annotations

import numpy as np

from pkm.errors import UnreachableError

__all__ = ["feed_profile", "node_times", "s_at"]

_EPS = 1e-12


def _linear_bounds(a: np.ndarray, b: np.ndarray, amax: np.ndarray) -> tuple[np.ndarray, ...]:
    """Coefficients of the bounds of u, linear in x, for each row of slopes ``a`` and curvatures ``b``.

    ``-amax_j <= a_j u + b_j x <= amax_j`` for every column j with ``a_j != 0`` is
    ``max_j(l0_j + c_j x) <= u <= min_j(h0_j + c_j x)`` with ``l0 = -amax/|a|``,
    ``h0 = amax/|a|`` and ``c = -b/a`` (columns with ``a_j = 0`` bound nothing).

    Returns:
        (l0, h0, c), each of the shape of ``a``.
    """
    act = np.abs(a) > _EPS
    safe = np.where(act, a, 1.0)
    l0 = np.where(act, -amax / np.abs(safe), -np.inf)
    h0 = np.where(act, amax / np.abs(safe), np.inf)
    c = np.where(act, -b / safe, 0.0)
    return l0, h0, c


def _mvc(a: np.ndarray, b: np.ndarray, amax: np.ndarray) -> np.ndarray:
    """Largest x (n,) at each node for which some u meets every acceleration limit."""
    n, m = a.shape
    xmax = np.full(n, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(m):
            tiny = np.abs(a[:, i]) <= _EPS
            xmax = np.where(tiny & (np.abs(b[:, i]) > _EPS), np.minimum(xmax, amax[i] / np.abs(b[:, i])), xmax)
        # pair (i, j): lower_i(x) <= upper_j(x), with lower/upper of u linear in x
        for i in range(m):
            for j in range(m):
                if i == j:
                    continue
                ai, aj = a[:, i], a[:, j]
                ok = (np.abs(ai) > _EPS) & (np.abs(aj) > _EPS)
                si, sj = np.sign(ai), np.sign(aj)
                # lower_i = (-A_i si - b_i x)/a_i, upper_j = (A_j sj - b_j x)/a_j
                c0 = amax[j] * sj / aj + amax[i] * si / ai  # >= 0: x = 0 is feasible
                c1 = -b[:, j] / aj + b[:, i] / ai  # upper_j - lower_i = c0 + c1 x
                lim = np.where(ok & (c1 < 0), c0 / -c1, np.inf)
                xmax = np.minimum(xmax, lim)
    return xmax


def feed_profile(
    s: np.ndarray, rho: np.ndarray, feed_cap: np.ndarray, corner: np.ndarray, vmax, amax, dt: float
) -> np.ndarray:
    """Squared path speed ``x = s_dot**2`` ((m/s)^2) at the nodes, within every limit of the module docstring.

    Args:
        s: Node arc lengths (n,), m, increasing.
        rho: Actuator positions at the nodes (n, m), m.
        feed_cap: Largest path speed at each node (n,), m/s.
        corner: Nodes where the path's tangent turns (n,) bool.
        vmax: Velocity limits (m,), m/s.
        amax: Acceleration limits (m,), m/s^2.
        dt: Sampling period of the plan, s (sets the corner speeds).

    Returns:
        x (n,), zero at both ends.
    """
    vmax, amax = np.asarray(vmax, float), np.asarray(amax, float)
    n = s.size
    h = np.diff(s)
    d = np.diff(rho, axis=0) / h[:, None]  # slope on each cell (n-1, m)
    a = np.empty_like(rho)
    b = np.zeros_like(rho)
    a[0], a[-1] = d[0], d[-1]
    if n > 2:
        w = h[:-1] / (h[:-1] + h[1:])
        a[1:-1] = (1 - w)[:, None] * d[:-1] + w[:, None] * d[1:]
        b[1:-1] = (d[1:] - d[:-1]) / (0.5 * (h[:-1] + h[1:]))[:, None]
    cap = np.asarray(feed_cap, float) ** 2
    with np.errstate(divide="ignore"):
        for i in range(rho.shape[1]):
            left = np.abs(np.concatenate([d[:1, i], d[:, i]]))
            right = np.abs(np.concatenate([d[:, i], d[-1:, i]]))
            cap = np.minimum(cap, (vmax[i] / np.maximum(np.maximum(left, right), _EPS)) ** 2)
            jump = np.abs(np.concatenate([[0.0], d[1:, i] - d[:-1, i], [0.0]]))
            cap = np.where(corner, np.minimum(cap, (amax[i] * dt / (2 * np.maximum(jump, _EPS))) ** 2), cap)
    b[corner] = 0.0  # the jump at a corner is bounded by the corner speed instead
    cap = np.minimum(cap, _mvc(a, b, amax))
    cap[0] = cap[-1] = 0.0
    # The steps between nodes k and k+1 keep u constant on the cell, whose own slope d[k] the
    # actuators follow. Both it and the node's slope bound u: they differ at a corner, where the
    # node's slope (the mean of either side's) nearly vanishes if the path turns back (the
    # actuators reverse) and alone would allow any deceleration into the corner.
    am2 = np.concatenate([amax, amax])
    # backward: the largest x_k from which x_{k+1} can still be reached decelerating
    l0, _, c = _linear_bounds(np.concatenate([a[1:], d], 1), np.concatenate([b[1:], b[1:]], 1), am2)
    x = cap.tolist()
    hl = h.tolist()
    L0, C = l0.tolist(), c.tolist()
    for k in range(n - 2, -1, -1):
        xn = x[k + 1]
        lo = max(p + q * xn for p, q in zip(L0[k], C[k], strict=True))
        if lo > -np.inf:
            x[k] = min(x[k], max(xn - 2 * hl[k] * lo, 0.0))
    # forward: accelerate as hard as allowed, never above the backward profile
    _, h0, c = _linear_bounds(np.concatenate([a[:-1], d], 1), np.concatenate([b[:-1], b[:-1]], 1), am2)
    H0, C = h0.tolist(), c.tolist()
    for k in range(n - 1):
        xk = x[k]
        hi = min(p + q * xk for p, q in zip(H0[k], C[k], strict=True))
        if hi < np.inf:
            x[k + 1] = min(x[k + 1], max(xk + 2 * hl[k] * hi, 0.0))
    return np.array(x)


def node_times(s: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Time (s) at each node, constant path acceleration between nodes.

    Raises:
        UnreachableError: two consecutive nodes at rest (the limits allow no motion there).
    """
    v = np.sqrt(np.maximum(x, 0.0))
    vs = v[:-1] + v[1:]
    stuck = np.flatnonzero(vs <= 0)
    if stuck.size:
        k = int(stuck[0])
        raise UnreachableError(f"the limits allow no motion at s = {s[k]:.6g} m along the path")
    return np.concatenate([[0.0], np.cumsum(2 * np.diff(s) / vs)])


def s_at(t: np.ndarray, s: np.ndarray, x: np.ndarray, tn: np.ndarray) -> np.ndarray:
    """Arc length (m) at times t (s), from node arc lengths s, squared speeds x and node times tn."""
    t = np.asarray(t, float)
    k = np.clip(np.searchsorted(tn, t, side="right") - 1, 0, s.size - 2)
    h = np.diff(s)[k]
    u = (x[k + 1] - x[k]) / (2 * h)
    tau = np.clip(t - tn[k], 0.0, tn[k + 1] - tn[k])
    out = s[k] + np.sqrt(np.maximum(x[k], 0.0)) * tau + 0.5 * u * tau**2
    out = np.clip(out, s[k], s[k + 1])
    return np.where(t >= tn[-1], s[-1], out)
