"""Vectorized (numpy) kinematics of the paper's machine for N points at once.

Analytic inverse kinematics, pose angles, J_op, J_o and kappa over arrays;
singular points give kappa = inf, points outside the workspace are masked
(``inside`` False, values nan), never an unmasked nan.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pkm.errors import DesignError, PkmError
from pkm.paper.analytic import gammas, working_mode_rho, working_mode_rho_into
from pkm.paper.closed_form import J_op
from pkm.paper.design import Design
from pkm.paper.frames import slider_axes_world

__all__ = [
    "MAX_RESOLUTION",
    "KappaMap",
    "bounding_box",
    "evaluate_points",
    "forward_points",
    "generic_jacobians",
    "inverse_points",
    "kappa_2rows",
    "kappa_map",
    "kappa_points",
]


def kappa_2rows(J: np.ndarray) -> np.ndarray:
    """Condition number of stacked 2 x n matrices, closed form (no SVD).

    kappa = lambda_max / sqrt(det K) with K = J J^T, lambda_max its largest
    eigenvalue and det K by Cauchy-Binet (sum of squared 2x2 minors), which
    stays accurate near rank loss. ``inf`` where det K = 0.
    """
    J = np.asarray(J, float)
    a, b = J[..., 0, :], J[..., 1, :]
    k11 = np.einsum("...i,...i->...", a, a)
    k22 = np.einsum("...i,...i->...", b, b)
    k12 = np.einsum("...i,...i->...", a, b)
    n = J.shape[-1]
    det = np.zeros(J.shape[:-2])
    for i in range(n):
        for j in range(i + 1, n):
            m = a[..., i] * b[..., j] - a[..., j] * b[..., i]
            det = det + m * m
    lam = 0.5 * (k11 + k22 + np.sqrt((k11 - k22) ** 2 + 4.0 * k12 * k12))
    with np.errstate(divide="ignore", invalid="ignore"):
        k = lam / np.sqrt(det)
    return np.where(det > 0, k, np.inf)


_CHUNK = 1 << 14  # points per kernel call: keeps temporaries in cache (1 << 16: 15 % slower) and memory flat


def _kappa_values(design: Design, cx, cy, p1, p2):
    """kappa_o, kappa_op and the assembly-mode mask ``s > 0`` at points C (world, m)
    with their working-mode slider positions p1, p2 (flat arrays of points already
    known to be reachable within the slider limits). Values are computed where the mask
    holds (the others are not returned).

    No trigonometry: with r4 = (C - A)/L, r5 = (C - B)/L in world coordinates,
    s = sin(g2 + g3) = r4 x r5, ca = cos(g1 - g3) = -r1.r4, cb = cos(g1 - g2) = -r2.r5,
    and the columns of J_op are (ca/s) rot90(r5), (cb/s) rot-90(r4) and -r3
    (eq. 13 rotated from T to the world; kappa does not change under a rotation).
    kappa = lambda_max / sqrt(det K) for K = J J^T (closed form of the 2 x 2 K; det K
    by Cauchy-Binet), inf where det K = 0.

    Returns:
        (mask s > 0, kappa_o, kappa_op) with the two kappas over the masked points.
    """
    r1, r2, r3 = slider_axes_world(design)
    inv_L = 1.0 / design.length
    r4x, r4y = (cx - p1 * r1[0]) * inv_L, (cy - p1 * r1[1]) * inv_L
    r5x, r5y = (cx - p2 * r2[0]) * inv_L, (cy - p2 * r2[1]) * inv_L
    s = r4x * r5y - r4y * r5x
    mode = s > 0
    if not mode.all():
        r4x, r4y, r5x, r5y, s = r4x[mode], r4y[mode], r5x[mode], r5y[mode], s[mode]
    ds = 1.0 / s
    ca = -(r1[0] * r4x + r1[1] * r4y) * ds
    cb = -(r2[0] * r5x + r2[1] * r5y) * ds
    a1, b1 = -r5y * ca, r5x * ca  # (ca/s) rot90(r5)
    a2, b2 = r4y * cb, -r4x * cb  # (cb/s) rot-90(r4)
    p, q = -r3[0], -r3[1]
    # kappa_o: 2x2 [[a1, a2], [b1, b2]]; kappa_op adds the column (p, q)
    m12 = a1 * b2 - a2 * b1
    k11 = a1 * a1
    k11 += a2 * a2
    k22 = b1 * b1
    k22 += b2 * b2
    k12 = a1 * b1
    k12 += a2 * b2
    det_o = m12 * m12
    with np.errstate(divide="ignore", invalid="ignore"):
        d = k11 - k22
        d *= d
        w = k12 * k12
        w *= 4.0
        d += w
        np.sqrt(d, out=d)
        d += k11
        d += k22
        d *= 0.5  # lambda_max of K_o
        np.abs(m12, out=m12)
        kap_o = np.divide(d, m12, out=d)
        kap_o[det_o == 0] = np.inf  # det_o > 0 everywhere else (also for nan: never here)
        k11 += p * p
        k22 += q * q
        k12 += p * q
        m13 = a1 * q
        m13 -= p * b1
        m23 = a2 * q
        m23 -= p * b2
        det_op = m13
        det_op *= m13
        m23 *= m23
        det_op += m23
        det_op += det_o
        d = k11 - k22
        d *= d
        k12 *= k12
        k12 *= 4.0
        d += k12
        np.sqrt(d, out=d)
        d += k11
        d += k22
        d *= 0.5
        singular = det_op == 0
        np.sqrt(det_op, out=det_op)
        kap_op = np.divide(d, det_op, out=d)
        kap_op[singular] = np.inf
    return mode, kap_o, kap_op


def _kappa_kernel(design: Design, cx: np.ndarray, cy: np.ndarray, inside, k_o, k_op, rho1=None, rho2=None):
    """Working-mode IK, mask and kappa_o/kappa_op for flat arrays of C (world, m), in place
    (nan outside the mask; kappas computed only inside, by :func:`_kappa_values`)."""
    r1, r2, _ = slider_axes_world(design)
    L = design.length
    (lo1, hi1), (lo2, hi2) = design.rho_limits[:2]
    cc = cx * cx + cy * cy
    ok = np.ones(cx.shape, bool)
    rhos = []
    for r, lo, hi in ((r1, lo1, hi1), (r2, lo2, hi2)):
        rho, reach = working_mode_rho(L, cc, cx * r[0] + cy * r[1])
        ok &= reach
        ok &= rho >= lo
        ok &= rho <= hi
        rhos.append(rho)
    idx = np.flatnonzero(ok)
    p1, p2 = rhos[0][idx], rhos[1][idx]
    mode, kap_o, kap_op = _kappa_values(design, cx[idx], cy[idx], p1, p2)
    ok[idx[~mode]] = False
    idx = idx[mode]
    inside[:] = ok
    k_o.fill(np.nan)
    k_op.fill(np.nan)
    k_o[idx] = kap_o
    k_op[idx] = kap_op
    if rho1 is not None:
        rho1.fill(np.nan)
        rho2.fill(np.nan)
        rho1[idx] = p1[mode]
        rho2[idx] = p2[mode]


class KappaMap:
    """kappa_o and kappa_op sampled over the workspace's bounding box.

    Attributes:
        x, y: Grid coordinates of C in the world frame (m), 1-D arrays.
        inside: Mask (len(y), len(x)): C reachable in the working mode within
            the slider limits.
        kappa_o, kappa_op: Condition numbers (nan outside, inf at singularities).
        design: The design mapped.
        rho, gamma2, gamma3: Slider positions (len(y), len(x), 2) in m and pose
            angles in rad (nan outside), computed on first access.
    """

    def __init__(self, x, y, inside, kappa_o, kappa_op, design):
        self.x, self.y, self.inside, self.kappa_o, self.kappa_op, self.design = x, y, inside, kappa_o, kappa_op, design
        self._ev = None

    def _evaluated(self) -> dict:
        if self._ev is None:
            self._ev = evaluate_points(self.design, np.stack(np.meshgrid(self.x, self.y), -1))
        return self._ev

    @property
    def rho(self) -> np.ndarray:
        return self._evaluated()["rho"]

    @property
    def gamma2(self) -> np.ndarray:
        return self._evaluated()["gamma2"]

    @property
    def gamma3(self) -> np.ndarray:
        return self._evaluated()["gamma3"]

    @property
    def cell_area(self) -> float:
        """Area of one grid cell, m^2."""
        return float((self.x[1] - self.x[0]) * (self.y[1] - self.y[0]))


def kappa_points(design: Design, c_world: np.ndarray) -> dict:
    """Fast mask, rho, kappa_o and kappa_op for points C (..., 2), world, m (no angles, no J).

    Same values as :func:`evaluate_points` (tested), computed in chunks without
    trigonometry.
    """
    C = np.asarray(c_world, float)
    shape = C.shape[:-1]
    cx, cy = C[..., 0].ravel(), C[..., 1].ravel()
    n = cx.size
    inside = np.empty(n, bool)
    ko, kop, r1, r2 = (np.empty(n) for _ in range(4))
    for a in range(0, n, _CHUNK):
        b = min(a + _CHUNK, n)
        _kappa_kernel(design, cx[a:b], cy[a:b], inside[a:b], ko[a:b], kop[a:b], r1[a:b], r2[a:b])
    return {
        "inside": inside.reshape(shape),
        "rho": np.stack([r1, r2], -1).reshape(*shape, 2),
        "kappa_o": ko.reshape(shape),
        "kappa_op": kop.reshape(shape),
    }


def evaluate_points(design: Design, c_world: np.ndarray) -> dict:
    """IK, working-mode mask, pose angles, J_op and kappa for points C (..., 2), world, m.

    Returns:
        dict with ``inside`` (bool mask), ``rho`` (..., 2), ``gamma2``, ``gamma3``,
        ``J_op`` (..., 2, 3), ``kappa_o``, ``kappa_op`` (nan where not inside).
    """
    r1, r2, _ = slider_axes_world(design)
    C = np.asarray(c_world, float)
    L = design.length
    cc = np.einsum("...i,...i->...", C, C)
    rhos, ok = [], np.ones(C.shape[:-1], bool)
    for r, (lo, hi) in zip((r1, r2), design.rho_limits[:2], strict=True):
        cr = C @ r
        disc = L * L - cc + cr * cr
        ok &= disc >= 0
        rho = cr + np.sqrt(np.maximum(disc, 0.0))
        ok &= (rho >= lo) & (rho <= hi)
        rhos.append(rho)
    rho = np.stack(rhos, -1)
    g2, g3 = gammas(design, rho[..., 0], rho[..., 1], C)
    ok &= np.sin(g2 + g3) > 0  # assembly mode of docs/model.md section 2
    J = J_op(design.gamma1, g2, g3, strict=False)
    Jm = np.where(ok[..., None, None], J, 0.0)
    k_op = np.where(ok, kappa_2rows(Jm), np.nan)
    k_o = np.where(ok, kappa_2rows(Jm[..., :2]), np.nan)
    nan = np.where(ok, 0.0, np.nan)
    return {
        "inside": ok,
        "rho": rho + nan[..., None],
        "gamma2": g2 + nan,
        "gamma3": g3 + nan,
        "J_op": J + nan[..., None, None],
        "kappa_o": k_o,
        "kappa_op": k_op,
    }


def bounding_box(design: Design) -> tuple[float, float, float, float]:
    """World bounding box (xmin, xmax, ymin, ymax) in m containing W_o."""
    r1, r2, _ = slider_axes_world(design)
    pts = np.array([lim * r for r, lims in zip((r1, r2), design.rho_limits[:2], strict=True) for lim in lims])
    L = design.length
    return (pts[:, 0].min() - L, pts[:, 0].max() + L, pts[:, 1].min() - L, pts[:, 1].max() + L)


#: Largest ``resolution`` of :func:`kappa_map` (points per axis): 5000^2 points take about 0.6 GB.
MAX_RESOLUTION = 5000


def _resolution(resolution) -> int:
    """``resolution`` as an int in [2, MAX_RESOLUTION], checked before anything is allocated."""
    r = resolution
    if isinstance(r, np.ndarray) and r.ndim == 0 and r.dtype.kind in "iu":
        r = r.item()
    if isinstance(r, (bool, np.bool_)) or not isinstance(r, (int, np.integer)):
        shown = repr(r) if len(repr(r)) <= 40 else repr(r)[:37] + "..."
        raise PkmError(f"resolution must be an integer (points per axis), got {shown}")
    if not 2 <= r <= MAX_RESOLUTION:
        raise PkmError(f"resolution must be in [2, {MAX_RESOLUTION}] points per axis, got {int(r)}")
    return int(r)


#: Points per block of :func:`kappa_map` (rows of the grid times its full width; the blocks
#: themselves span only the candidate columns): 2^13 / 2^14 / 2^15 / 2^16 measured 21.8 / 18.6 /
#: 17.0 / 16.7 ms at resolution 1000 (load ~3.5); 2^15 keeps the buffers in L2.
_MAP_CHUNK = 1 << 15


def _interval_of_linear(a: float, b: np.ndarray, lo: float, hi: float):
    """Per row, the x-interval (m) where ``a x + b`` is in [lo, hi]; (inf, -inf) when empty."""
    if a != 0.0:
        x1, x2 = (lo - b) / a, (hi - b) / a
        return np.minimum(x1, x2), np.maximum(x1, x2)
    hit = (b >= lo) & (b <= hi)
    return np.where(hit, -np.inf, np.inf), np.where(hit, np.inf, -np.inf)


def _stadium_rows(r: np.ndarray, lo: float, hi: float, L: float, y: np.ndarray):
    """Per grid row y (m), the x-interval (m) of the points within L of the segment
    [lo r, hi r] (every C with a slider position rho in [lo, hi] and |C - rho r| = L lies in
    it): the union of its two end disks and its band; (inf, -inf) when the row misses it.
    The stadium is convex, so the union of the three pieces is one interval."""
    xl, xh = np.full(y.shape, np.inf), np.full(y.shape, -np.inf)
    for t in (lo, hi):
        h2 = L * L - (y - t * r[1]) ** 2
        hit = h2 >= 0
        h = np.sqrt(np.where(hit, h2, 0.0))
        xl = np.where(hit, np.minimum(xl, t * r[0] - h), xl)
        xh = np.where(hit, np.maximum(xh, t * r[0] + h), xh)
    l1, h1 = _interval_of_linear(-r[1], r[0] * y, -L, L)  # |C.n| <= L, n = rot90(r)
    l2, h2_ = _interval_of_linear(r[0], r[1] * y, lo, hi)  # lo <= C.r <= hi
    bl, bh = np.maximum(l1, l2), np.minimum(h1, h2_)
    band = bl <= bh
    return np.where(band, np.minimum(xl, bl), xl), np.where(band, np.maximum(xh, bh), xh)


def _candidate_columns(design: Design, x: np.ndarray, y: np.ndarray):
    """Per grid row, the column range [ja, jb) outside which no point can be inside:
    the intersection of the two slider stadia, widened by one grid step and more on each
    side (far beyond rounding), so the points left out fail the exact test by a margin."""
    r1, r2, _ = slider_axes_world(design)
    L = design.length
    (lo1, hi1), (lo2, hi2) = design.rho_limits[:2]
    a1, b1 = _stadium_rows(r1, lo1, hi1, L, y)
    a2, b2 = _stadium_rows(r2, lo2, hi2, L, y)
    xl, xh = np.maximum(a1, a2), np.minimum(b1, b2)
    n = x.size
    dx = (x[-1] - x[0]) / (n - 1)
    empty = ~(xl <= xh)
    ja = np.floor((np.where(empty, x[0], xl) - x[0]) / dx) - 1
    jb = np.ceil((np.where(empty, x[0], xh) - x[0]) / dx) + 2
    ja = np.clip(ja, 0, n).astype(np.intp)
    jb = np.clip(jb, 0, n).astype(np.intp)
    ja[empty] = 0
    jb[empty] = 0
    return ja, jb


def kappa_map(
    resolution: int = 1000,
    gamma1_deg: float = 45.0,
    theta1_deg: float = 45.0,
    length: float = 1.0,
    limits=None,
    design: Design | None = None,
) -> KappaMap:
    """kappa_o and kappa_op over resolution x resolution points of W_o's bounding box.

    Args:
        resolution: Points per axis, an integer in [2, :data:`MAX_RESOLUTION`]
            (checked before any allocation).
        gamma1_deg: Half the angle between the slider axes, deg.
        theta1_deg: Direction of the table axis from x0, deg.
        length: Link length L, m.
        limits: rho limits ((lo, hi),) * 3 in m; default the paper's.
        design: A :class:`Design` instead of the four parameters above.

    Raises:
        PkmError: a resolution that is not an integer in range; DesignError for
            design parameters that are not finite real numbers (str, None,
            complex, nan), or ``limits`` that are not three pairs.
    """
    n = _resolution(resolution)
    if design is None:
        kw: dict[str, Any] = {}
        if limits is not None:
            try:
                if isinstance(limits, (str, bytes, dict)):
                    raise TypeError
                kw = {"rho_limits": tuple(limits)}
            except TypeError:
                raise DesignError(f"limits must be three (lower, upper) pairs in m, got {str(limits)[:40]}") from None
        design = Design.from_degrees(gamma1_deg, theta1_deg, length, **kw)
    elif not isinstance(design, Design):
        raise PkmError(f"design must be a pkm Design, got {type(design).__name__}")
    xmin, xmax, ymin, ymax = bounding_box(design)
    x = np.linspace(xmin, xmax, n)
    y = np.linspace(ymin, ymax, n)
    inside = np.zeros((n, n), bool)
    ko, kop = np.full((n, n), np.nan), np.full((n, n), np.nan)
    r1, r2, _ = slider_axes_world(design)
    L = design.length
    (lo1, hi1), (lo2, hi2) = design.rho_limits[:2]
    ja, jb = _candidate_columns(design, x, y)
    # the grid is x by y: |C|^2 and C.r_i are sums of per-column and per-row terms (the same
    # products as over the whole grid, so the same bits)
    x2, y2 = x * x, y * y
    xr1, yr1, xr2, yr2 = x * r1[0], y * r1[1], x * r2[0], y * r2[1]
    rows = max(1, _MAP_CHUNK // n)
    size = rows * n
    base_b, rho1_b, rho2_b, work_b = (np.empty(size) for _ in range(4))
    ok_b, m_b = np.empty(size, bool), np.empty(size, bool)
    flat_in, flat_ko, flat_kop = inside.reshape(-1), ko.reshape(-1), kop.reshape(-1)
    for a in range(0, n, rows):
        b = min(a + rows, n)
        has = jb[a:b] > ja[a:b]
        if not has.any():
            continue
        c0, c1 = int(ja[a:b][has].min()), int(jb[a:b][has].max())
        w = c1 - c0
        shape, k = (b - a, w), (b - a) * w
        base, rho1, rho2, work = (buf[:k].reshape(shape) for buf in (base_b, rho1_b, rho2_b, work_b))
        ok, m = ok_b[:k].reshape(shape), m_b[:k].reshape(shape)
        np.add(x2[c0:c1], y2[a:b, None], out=base)  # |C|^2
        np.subtract(L * L, base, out=base)  # L^2 - |C|^2
        for rho, xr, yr, lo, hi, mask in ((rho1, xr1, yr1, lo1, hi1, ok), (rho2, xr2, yr2, lo2, hi2, m)):
            np.add(xr[c0:c1], yr[a:b, None], out=rho)  # C.r
            working_mode_rho_into(base, rho, rho, work)  # nan where unreachable: fails both limits
            np.greater_equal(rho, lo, out=mask)
            if mask is m:
                ok &= m
            np.less_equal(rho, hi, out=m)
            ok &= m
        idx = np.flatnonzero(ok)  # in the block, row-major
        if not idx.size:
            continue
        i, j = np.divmod(idx, w)
        mode, kap_o, kap_op = _kappa_values(design, x[c0 + j], y[a + i], rho1.reshape(-1)[idx], rho2.reshape(-1)[idx])
        g = (i + a) * n + (j + c0)
        if not mode.all():
            g = g[mode]
        flat_in[g] = True
        flat_ko[g] = kap_o
        flat_kop[g] = kap_op
    return KappaMap(x, y, inside, ko, kop, design)


def forward_points(design: Design, rho) -> dict:
    """Analytic forward kinematics + J_op + kappa for N slider triples at once.

    Args:
        design: The design.
        rho: (N, 3) or (N, 2) slider values, m (rho3 = 0 when absent).

    Returns:
        dict with ``valid`` (loop closes, det A_op > 0; joint limits are not
        applied), ``c_world`` (N, 2), ``c_table`` (N, 2), ``gamma2``, ``gamma3``
        (rad), ``J_op`` (N, 2, 3), ``kappa_o``, ``kappa_op``; nan where not valid.
    """
    from pkm.paper.analytic import forward_c
    from pkm.paper.closed_form import _real_array
    from pkm.paper.frames import world_to_table

    if not isinstance(design, Design):
        raise PkmError(f"design must be a pkm Design, got {type(design).__name__}")
    rho = _real_array(rho, "rho (m)")
    if rho.ndim != 2 or rho.shape[1] not in (2, 3):
        raise PkmError(f"rho must have shape (N, 2) or (N, 3), got {rho.shape}")
    r3 = rho[:, 2] if rho.shape[1] == 3 else np.zeros(rho.shape[0])
    C = forward_c(design, rho[:, 0], rho[:, 1], strict=False)
    valid = np.all(np.isfinite(C), -1) & np.all(np.isfinite(rho), -1)
    C = np.where(valid[:, None], C, 0.0)
    g2, g3 = gammas(design, rho[:, 0], rho[:, 1], C)
    J = J_op(design.gamma1, g2, g3, strict=False)
    nan = np.where(valid, 0.0, np.nan)
    Jm = np.where(valid[:, None, None], J, 0.0)
    return {
        "valid": valid,
        "c_world": C + nan[:, None],
        "c_table": world_to_table(design, C, r3) + nan[:, None],
        "gamma2": g2 + nan,
        "gamma3": g3 + nan,
        "J_op": J + nan[:, None, None],
        "kappa_o": np.where(valid, kappa_2rows(Jm[:, :, :2]), np.nan),
        "kappa_op": np.where(valid, kappa_2rows(Jm), np.nan),
    }


def inverse_points(design: Design, c_table, rho3) -> dict:
    """Working-mode inverse kinematics for N tool positions on the table at once.

    Args:
        design: The design.
        c_table: (N, 2) positions of C in the table frame T, m.
        rho3: (N,) table positions, m.

    Returns:
        dict with ``inside`` (reachable in the working mode within the slider
        limits), ``rho`` (N, 3) in m, ``kappa_o``, ``kappa_op``; nan where not inside.
    """
    from pkm.paper.closed_form import _real_array
    from pkm.paper.frames import table_to_world

    c_table = _real_array(c_table, "c_table (m)")
    if c_table.ndim < 1 or c_table.shape[-1] != 2:
        raise PkmError(f"c_table must have shape (..., 2), got {c_table.shape}")
    try:
        rho3 = np.broadcast_to(_real_array(rho3, "rho3 (m)"), c_table.shape[:-1])
    except ValueError:
        raise PkmError(f"rho3 does not broadcast to {c_table.shape[:-1]}") from None
    Cw = table_to_world(design, c_table, rho3)
    ev = kappa_points(design, Cw)
    rho = np.concatenate([ev["rho"], np.where(ev["inside"], rho3, np.nan)[..., None]], -1)
    return {"inside": ev["inside"], "rho": rho, "kappa_o": ev["kappa_o"], "kappa_op": ev["kappa_op"]}


def generic_jacobians(robot, Q, frame: str = "tool", reference: str = "table", rows: str = "xy") -> np.ndarray:
    """J of any loaded robot at N configurations (see :func:`pkm.core.jacobian.closed_loop_jacobians`)."""
    from pkm.core.jacobian import closed_loop_jacobians

    return closed_loop_jacobians(robot, Q, frame, reference, rows)
