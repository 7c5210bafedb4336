"""Workspaces W_o and W_op of the paper's machine (docs/model.md section 7), sampled on grids.

W_o: the points C the Orthoglide reaches within its slider limits, in the
working mode of docs/model.md section 2. W_op: the points of the workpiece (table
frame T) the assisted PKM reaches, W_o swept along the table axis over
[rho3_min, rho3_max]. The paper states area(W_op) = area(W_o) + l_t * delta_rho3,
l_t the length of the largest transversal line (perpendicular to the table axis)
the PKM can draw on the table; :func:`workspace` checks it.

Areas in m^2, lengths in m. Grids are cell-centred, so areas are cell counts
times the cell area (error of the order of the boundary length times the cell
size).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pkm.paper.batch import bounding_box, kappa_points
from pkm.paper.design import Design
from pkm.paper.frames import table_rotation

__all__ = ["Region", "Workspace", "area_by_jacobian", "grid_error", "workspace"]


@dataclass(frozen=True)
class Region:
    """A sampled planar region.

    Attributes:
        x, y: Cell-centre coordinates (m), 1-D arrays.
        mask: (len(y), len(x)) booleans, True inside.
        frame: ``"world"`` or ``"table"``.
    """

    x: np.ndarray
    y: np.ndarray
    mask: np.ndarray
    frame: str

    @property
    def cell_area(self) -> float:
        """Area of one cell, m^2."""
        return float((self.x[1] - self.x[0]) * (self.y[1] - self.y[0]))

    @property
    def area(self) -> float:
        """Sampled area, m^2."""
        return float(self.mask.sum()) * self.cell_area

    def boundary(self) -> np.ndarray:
        """Centres (k, 2) of the inside cells that touch an outside cell (4-neighbourhood), m."""
        m = np.pad(self.mask, 1)
        inner = m[1:-1, 1:-1] & m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]
        edge = self.mask & ~inner
        iy, ix = np.nonzero(edge)
        return np.stack([self.x[ix], self.y[iy]], -1)


@dataclass(frozen=True)
class Workspace:
    """W_o, W_op and the quantities of the paper's formula.

    Attributes:
        design: The design.
        W_o: W_o in the world frame.
        W_o_table: W_o in table coordinates at rho3 = 0 (same area).
        W_op: W_op in table coordinates.
        l_t: Longest chord of W_o perpendicular to the table axis, m.
        l_t_segment: Its end points in table coordinates (m), or None.
        width: Extent of W_o across the table axis (its projection on x_T), m.
        delta_rho3: rho3_max - rho3_min, m.
        formula_area: area(W_o) + l_t * delta_rho3, m^2.
        formula_error: area(W_op) - formula_area, m^2.
    """

    design: Design
    W_o: Region
    W_o_table: Region
    W_op: Region
    l_t: float
    l_t_segment: tuple | None
    width: float
    delta_rho3: float
    formula_area: float
    formula_error: float


def _centres(lo: float, hi: float, h: float) -> np.ndarray:
    n = max(int(math.ceil((hi - lo) / h)), 2)
    return lo + h * (np.arange(n) + 0.5)


def workspace(design: Design, cell: float = 0.005) -> Workspace:
    """W_o and W_op of a design, sampled with square cells of side ``cell`` (m)."""
    xmin, xmax, ymin, ymax = bounding_box(design)
    x = _centres(xmin, xmax, cell)
    y = _centres(ymin, ymax, cell)
    Wo = Region(x, y, kappa_points(design, np.stack(np.meshgrid(x, y), -1))["inside"], "world")

    # table frame grid: x_T across the table axis, y_T along it; the sweep moves
    # points by -rho3 along y_T
    R = table_rotation(design)
    corners = np.array([[xmin, ymin], [xmin, ymax], [xmax, ymin], [xmax, ymax]]) @ R
    lo3, hi3 = design.rho_limits[2]
    tx = _centres(corners[:, 0].min(), corners[:, 0].max(), cell)
    ty = _centres(corners[:, 1].min() - hi3, corners[:, 1].max() - lo3, cell)
    # W_o lies inside its bounding box: only the rows of ty that box covers need evaluating (the
    # others, added for the sweep, are outside W_o)
    rows = np.flatnonzero((ty >= corners[:, 1].min() - cell) & (ty <= corners[:, 1].max() + cell))
    mask_T = np.zeros((ty.size, tx.size), bool)
    P = np.stack(np.meshgrid(tx, ty[rows]), -1)
    mask_T[rows] = kappa_points(design, P @ R.T)["inside"]
    Wo_T = Region(tx, ty, mask_T, "table")
    # dilation along y_T: p in W_op iff p + rho3 y_T in W_o for some rho3 in [lo3, hi3]
    k_lo = int(round(lo3 / cell))
    k_hi = int(round(hi3 / cell))
    m = Wo_T.mask.astype(np.int32)
    csum = np.vstack([np.zeros((1, m.shape[1]), np.int32), np.cumsum(m, axis=0)])
    n = m.shape[0]
    rows = np.arange(n)
    a = np.clip(rows + k_lo, 0, n)
    b = np.clip(rows + k_hi + 1, 0, n)
    Wop = Region(tx, ty, (csum[b] - csum[a]) > 0, "table")

    width = float(Wo_T.mask.any(axis=0).sum()) * cell
    # l_t: the longest chord across the table axis, i.e. the longest run of
    # contiguous inside cells along x_T
    best, seg = 0, None
    for i, row in enumerate(Wo_T.mask):
        if row.any():
            d = np.diff(np.concatenate([[0], row.astype(np.int8), [0]]))
            starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
            k = int(np.argmax(ends - starts))
            if ends[k] - starts[k] > best:
                best = int(ends[k] - starts[k])
                seg = ((float(tx[starts[k]]), float(ty[i])), (float(tx[ends[k] - 1]), float(ty[i])))
    l_t = best * cell
    delta = hi3 - lo3
    formula = Wo.area + l_t * delta
    return Workspace(design, Wo, Wo_T, Wop, l_t, seg, width, delta, formula, Wop.area - formula)


def grid_error(design: Design, cell: float, ws: Workspace | None = None) -> float:
    """Estimated sampling error (m^2) of area(W_op) and of the formula at ``cell``.

    The differences to a grid twice as coarse (Richardson-style), plus the
    quantisation of l_t to whole cells (one cell times delta_rho3).
    """
    ws = ws or workspace(design, cell)
    ws2 = workspace(design, 2 * cell)
    return abs(ws.W_op.area - ws2.W_op.area) + abs(ws.formula_area - ws2.formula_area) + cell * ws.delta_rho3


def area_by_jacobian(design: Design, n: int = 1000) -> float:
    """area(W_o) from the slider space: the integral of |det dC/drho| over the slider
    positions that reach W_o (midpoint rule on an n x n grid of the limit box), m^2.

    An independent check of the sampled area: the forward map rho -> C is
    one-to-one on the working mode, so the area is the integral of its
    Jacobian determinant, |det J_o| = |cos(g1 - g3) cos(g1 - g2) / sin(g2 + g3)|.
    """
    from pkm.paper.analytic import forward_c, gammas, inverse_rho

    (a1, b1), (a2, b2) = design.rho_limits[:2]
    h1, h2 = (b1 - a1) / n, (b2 - a2) / n
    r1 = a1 + h1 * (np.arange(n) + 0.5)
    r2 = a2 + h2 * (np.arange(n) + 0.5)
    R1, R2 = np.meshgrid(r1, r2)
    C = forward_c(design, R1, R2, strict=False)
    ok = np.all(np.isfinite(C), axis=-1)
    C = np.where(ok[..., None], C, 0.0)
    # keep the slider pairs whose C is reached in the working mode by these same sliders
    back = inverse_rho(design, C, strict=False)
    ok &= np.all(np.isfinite(back), -1) & (np.abs(back[..., 0] - R1) < 1e-9) & (np.abs(back[..., 1] - R2) < 1e-9)
    g2, g3 = gammas(design, R1, R2, C)
    g1 = design.gamma1
    with np.errstate(divide="ignore", invalid="ignore"):
        det = np.abs(np.cos(g1 - g3) * np.cos(g1 - g2) / np.sin(g2 + g3))
    return float(np.sum(np.where(ok, det, 0.0)) * h1 * h2)
