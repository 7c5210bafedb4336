"""Workspace of a closed-loop robot from its sampled forward map.

Task points are the positions of the task frame in the reference frame (m)
at the solved samples, restricted to the rows of interest (``xy``: x and y;
``xyz`` and ``full``: x, y, z). For two rows the reached area (m^2) is computed
two ways:

- ``area_jacobian``: the integral of |det J| over the solved actuated cells
  (midpoint rule, J the 2 x 2 task Jacobian): the change of variables of the
  forward map, exact for an injective map up to the sampling of the boundary;
  defined when J is square (two actuators);
- ``area_task_grid``: a task-space grid of square cells whose centres lie in
  the image of at least one solved cell under the forward map linearised at
  its sample (a parallelogram for two actuators; for more, the union of the
  parallelograms of the cell's 2-faces, which is the image of the whole cell
  under a linear map): the union is counted once, so a map that folds over
  itself gives area_task_grid < area_jacobian.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

__all__ = ["TaskGrid", "area_jacobian", "boundary_mask", "task_grid", "task_points"]

_ROW_COORDS = {"xy": (0, 1), "xyz": (0, 1, 2), "full": (0, 1, 2)}


def task_points(
    robot, Q: np.ndarray, mask: np.ndarray, frame: str, reference: str = "world", rows: str = "xy"
) -> np.ndarray:
    """Positions (m) of ``frame`` in ``reference`` at ``Q[mask]`` (nan elsewhere), the rows' coordinates."""
    sel = list(_ROW_COORDS[rows])
    P = np.full((Q.shape[0], len(sel)), np.nan)
    idx = np.flatnonzero(mask)
    batch = getattr(robot, "frame_positions", None)
    if batch is not None and idx.size:  # the core's batch of frame_position (the same numbers)
        P[idx] = batch(Q[idx], frame, reference)[:, sel]
        return P
    fp = robot.frame_position
    for k in idx:
        P[k] = fp(Q[k], frame, reference)[sel]
    return P


def area_jacobian(J: np.ndarray, mask: np.ndarray, cell_volume: float) -> float | None:
    """sum |det J| * cell volume over ``mask`` (m^2), or None when J is not 2 x 2."""
    if J.shape[-2:] != (2, 2):
        return None
    Jm = J[mask]
    Jm = Jm[np.isfinite(Jm).all(axis=(1, 2))]
    det = Jm[:, 0, 0] * Jm[:, 1, 1] - Jm[:, 0, 1] * Jm[:, 1, 0]
    return float(np.sum(np.abs(det)) * cell_volume)


def boundary_mask(status: np.ndarray, shape: tuple[int, ...], solved_code: int, boundary_code: int) -> np.ndarray:
    """Solved samples that have a boundary (failed) sample among their axis neighbours."""
    st = status.reshape(shape)
    fail = st == boundary_code
    near = np.zeros_like(fail)
    for ax in range(len(shape)):
        a = [slice(None)] * len(shape)
        b = [slice(None)] * len(shape)
        a[ax], b[ax] = slice(0, -1), slice(1, None)
        near[tuple(a)] |= fail[tuple(b)]
        near[tuple(b)] |= fail[tuple(a)]
    return (near & (st == solved_code)).ravel()


@dataclass(frozen=True)
class TaskGrid:
    """The task-space grid of the cross-check.

    Attributes:
        x, y: Cell centres (m).
        mask: (len(y), len(x)) True inside the sampled image.
        cell: Cell side (m).
    """

    x: np.ndarray
    y: np.ndarray
    mask: np.ndarray
    cell: float

    @property
    def area(self) -> float:
        """Inside cells times the cell area, m^2."""
        return float(self.mask.sum()) * self.cell * self.cell


def _parallelograms(P: np.ndarray, J: np.ndarray, steps: np.ndarray):
    """Centres and edge vectors of the 2-faces' images of every cell (linearised)."""
    na = J.shape[2]
    C, U, V = [], [], []
    cols = J * steps[None, None, :]  # (K, 2, na): image of one cell edge per axis
    for j, k in itertools.combinations(range(na), 2):
        rest = [m for m in range(na) if m not in (j, k)]
        for signs in itertools.product((-0.5, 0.5), repeat=len(rest)):
            c = P.copy()
            for m, s in zip(rest, signs, strict=True):
                c = c + s * cols[:, :, m]
            C.append(c)
            U.append(cols[:, :, j])
            V.append(cols[:, :, k])
    return np.concatenate(C), np.concatenate(U), np.concatenate(V)


def task_grid(P: np.ndarray, J: np.ndarray, mask: np.ndarray, steps: np.ndarray, resolution: int) -> TaskGrid | None:
    """Rasterise the union of the linearised images of the solved cells on a square task grid.

    Args:
        P: (N, 2) task points (m).
        J: (N, 2, n_actuated) task Jacobians.
        mask: Samples to use (solved, J finite).
        steps: Actuated cell sizes.
        resolution: Task cells across the larger side of the points' bounding box.

    Returns:
        :class:`TaskGrid`, or None when P is not 2-D or no cell qualifies.
    """
    if P.shape[1] != 2 or J.shape[1] != 2 or J.shape[2] < 2:
        return None
    ok = mask & np.isfinite(J).all(axis=(1, 2)) & np.isfinite(P).all(axis=1)
    if not ok.any():
        return None
    C, U, V = _parallelograms(P[ok], J[ok], np.asarray(steps, float))
    det = U[:, 0] * V[:, 1] - U[:, 1] * V[:, 0]
    scale = np.hypot(*U.T) * np.hypot(*V.T)
    keep = np.abs(det) > 1e-12 * np.where(scale > 0, scale, 1.0)
    C, U, V, det = C[keep], U[keep], V[keep], det[keep]
    half = 0.5 * (np.abs(U) + np.abs(V))  # half extents of each parallelogram's bounding box
    lo, hi = (C - half).min(axis=0), (C + half).max(axis=0)
    cell = float(max(hi - lo) / resolution)
    nx, ny = (int(np.ceil((hi[i] - lo[i]) / cell)) + 1 for i in (0, 1))
    x = lo[0] + cell * (np.arange(nx) + 0.5)
    y = lo[1] + cell * (np.arange(ny) + 0.5)
    i0 = np.clip(np.floor((C[:, 0] - half[:, 0] - lo[0]) / cell).astype(int), 0, nx - 1)
    i1 = np.clip(np.floor((C[:, 0] + half[:, 0] - lo[0]) / cell).astype(int), 0, nx - 1)
    j0 = np.clip(np.floor((C[:, 1] - half[:, 1] - lo[1]) / cell).astype(int), 0, ny - 1)
    j1 = np.clip(np.floor((C[:, 1] + half[:, 1] - lo[1]) / cell).astype(int), 0, ny - 1)
    wx, wy = i1 - i0 + 1, j1 - j0 + 1
    mask_out = np.zeros((ny, nx), dtype=bool)
    cnt = wx * wy
    # expand (parallelogram, candidate cell) pairs in chunks to bound memory
    order = np.arange(C.shape[0])
    chunk_pairs = 2_000_000
    start = 0
    csum = np.cumsum(cnt)
    while start < order.size:
        base = csum[start - 1] if start else 0
        stop = int(np.searchsorted(csum, base + chunk_pairs, side="right"))
        stop = max(stop, start + 1)
        ids = np.repeat(order[start:stop], cnt[start:stop])
        offs = np.repeat(csum[start:stop] - cnt[start:stop] - base, cnt[start:stop])
        local = np.arange(ids.size) - offs
        ci = i0[ids] + local % wx[ids]
        cj = j0[ids] + local // wx[ids]
        dx = x[ci] - C[ids, 0]
        dy = y[cj] - C[ids, 1]
        # [U V] (s, t) = d  ->  s = (d x V) / det, t = (U x d) / det
        s = (dx * V[ids, 1] - dy * V[ids, 0]) / det[ids]
        t = (U[ids, 0] * dy - U[ids, 1] * dx) / det[ids]
        inside = (np.abs(s) <= 0.5) & (np.abs(t) <= 0.5)
        mask_out[cj[inside], ci[inside]] = True
        start = stop
    return TaskGrid(x, y, mask_out, cell)
