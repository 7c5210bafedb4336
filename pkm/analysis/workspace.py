"""Workspace of a closed-loop robot: the measure of the set of task points it reaches.

Task points are the positions of the task frame in the reference frame (m) on the
task's translational rows (``x``, ``y``, ``z`` among the rows; d of them). The
measure (d = 2: area, m^2; d = 3: volume, m^3) is that of the set of reached points,
computed by **occupancy of a task-space grid** of cubic cells (side ``cell``, m):

1. *Forward cells.* Every d-face of the actuated grid (a d-cube of 2^d samples along
   d of the actuated axes; for as many actuators as rows these are the grid's cells)
   whose corners were all solved on one connected piece of the continuation, on the
   same side of every parallel singularity (the sign of det J_c,p, when J_c,p is
   square) and away from it, is mapped to task space by its corners' *solved* task
   points (never by a Jacobian: near a singularity the Jacobian blows up, the points
   do not) and cut into simplices (2 triangles, 6 tetrahedra); a task cell whose
   centre lies in one of them is reached.
2. *Where the forward samples leave the boundary undecided* -- next to a sample
   where the continuation stopped (the workspace boundary is then a fold of the
   forward map or the end of a branch, not the actuated limits) and at faces whose
   image is :data:`STRETCH` times wider than the median face's (the map is stretched
   there, next to a parallel singularity) -- the cells beyond the reached ones are
   settled one by one by inverse position kinematics from a reached neighbour
   (:class:`pkm.analysis.reach.Reach`: the same assembly
   mode, the core's ``robot.inverse`` seeded by the neighbour), growing outwards until no
   new cell is reached.

The error estimate adds (o) the actuated grid's own discretisation: faces are flat
simplices, straight chords of a curved image, so the same measure is taken again from
every other actuated sample, A(2h) (cells decided by inverse kinematics, and isolated
samples, counted alike in both; for a volume on the task grid twice as coarse), and
:data:`CHORD_FRACTION` |A(h) - A(2h)| is added (the chord error falls as h^2); (a) the
change of the forward cells' measure between this
grid and one of cells twice as large (the resolution of the boundary), (b) three
standard deviations of the cell-centre rule on the band of cells on either side of
the found boundary (reached cells with an unreached neighbour and unreached cells
with a reached one, n of them: each misclassifies up to half a cell either way,
about uniformly, so 3 c^d sqrt(n / 12)) and (c) every cell left untested when the
inverse-kinematics budget ran out. A robot with fewer
actuators than translational rows reaches a set of measure zero (no measure).

``area_jacobian`` (the integral of |det J| over the solved cells, two actuators
and two rows) is kept as a cross-check: it equals the area only where J exists and
the forward map is one-to-one, and is not robust near a parallel singularity.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["Occupancy", "area_jacobian", "boundary_mask", "occupancy", "task_points"]

#: Task cells across the largest extent of the reached points, per actuated sample
#: along the finest axis (d = 2) and for d = 3.
CELLS_PER_SAMPLE = {2: 4, 3: 2}
#: Bounds on the task cells across the largest extent.
MIN_CELLS, MAX_CELLS = {2: 100, 3: 40}, {2: 240, 3: 60}
#: A face whose image is this many times wider than the median face's is under-resolved.
STRETCH = 3.0
#: A ghost point is extrapolated (not solved) where the curvature term of the quadratic through the
#: two samples next to it is at most this fraction of their chord.
GHOST_CURVATURE = 0.02
#: Largest number of inverse-kinematics cell tests per analysis (all pieces).
MAX_IK = 4000
#: The actuated-grid discretisation error of A(h) as a fraction of |A(h) - A(2h)|: 1/3 where the
#: chord error falls as h^2 exactly; at coarse grids the ratio A - A(2h) : A - A(h) falls below 4
#: (3.83 for a circle of 12 chords), hence 1/2.
CHORD_FRACTION = 0.5
#: Report the Richardson-extrapolated measure A(h) + (A(h) - A(2h)) / 3 (error |A(h) - A(2h)| / 3)
#: rather than A(h): measured on the test robots, it is not better everywhere (rasterisation noise
#: dominates A(h) - A(2h) on fine grids: +0.29 % on the arm at grid 48 where A(h) is -0.07 %).
RICHARDSON = False


def task_points(robot, Q: np.ndarray, mask: np.ndarray, frame: str, reference: str, coords) -> np.ndarray:
    """Positions (m) of ``frame`` in ``reference`` at ``Q[mask]`` (nan elsewhere), on coordinates ``coords``
    (0, 1, 2 for x, y, z)."""
    sel = list(coords)
    P = np.full((Q.shape[0], len(sel)), np.nan)
    idx = np.flatnonzero(mask)
    if not idx.size or not sel:
        return P
    batch = getattr(robot, "frame_positions", None)
    if batch is not None:  # the core's batch of frame_position (the same numbers)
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
class Occupancy:
    """The task-space occupancy grid of a workspace.

    Attributes:
        lower: (d,) corner of the grid (m).
        cell: Cell side (m).
        mask: Reached cells, indexed ``[i_x, i_y(, i_z)]`` along the task coordinates.
        error: Error estimate of :attr:`measure` (m^d).
        forward_cells: Cells reached by forward cells (step 1).
        ik_cells: Cells reached by inverse kinematics (step 2).
        ik_tried: Cells tested by inverse kinematics.
        ik_exhausted: True when the test budget ran out before the boundary was found, or
            undecided cells were left untested (no inverse kinematics for this robot); the
            untested cells are added to the error.
        correction: Richardson extrapolation of the actuated-grid discretisation (m^d):
            (A(h) - A(2h)) / 3, A(2h) the same measure from every other actuated sample.
        chord: The actuated-grid discretisation error estimate, :data:`CHORD_FRACTION`
            |A(h) - A(2h)| (m^d), part of :attr:`error`.
    """

    lower: np.ndarray
    cell: float
    mask: np.ndarray
    error: float
    forward_cells: int
    ik_cells: int
    ik_tried: int
    ik_exhausted: bool = False
    correction: float = 0.0
    chord: float = 0.0

    @property
    def dim(self) -> int:
        """d, the number of task coordinates."""
        return self.mask.ndim

    @property
    def measure(self) -> float:
        """Reached cells times the cell measure, plus :attr:`correction` (m^2 or m^3)."""
        return float(self.mask.sum()) * self.cell**self.dim + self.correction

    def centres(self, axis: int) -> np.ndarray:
        """Cell centres along one task axis (m)."""
        return self.lower[axis] + self.cell * (np.arange(self.mask.shape[axis]) + 0.5)


def _simplex_pattern(d: int) -> list[tuple[int, ...]]:
    """Corners (as bit masks over the d face axes) of the simplices cutting a d-cube."""
    if d == 2:
        return [(0, 1, 3), (0, 3, 2)]
    out = []
    for perm in itertools.permutations(range(d)):  # Kuhn: 000 -> e_p0 -> e_p0 + e_p1 -> 111
        v, path = 0, [0]
        for ax in perm:
            v |= 1 << ax
            path.append(v)
        out.append(tuple(path))
    return out


def _faces(valid: np.ndarray, same: np.ndarray | None, shape, d: int):
    """Flat sample indices (F, 2^d) of the corners of every valid d-face (corner bit b <-> face axis b)."""
    k = len(shape)
    strides = [int(np.prod(shape[a + 1 :])) for a in range(k)]
    V = valid.reshape(shape)
    out = []
    for axes in itertools.combinations(range(k), d):
        sl = tuple(slice(0, n - 1) if a in axes else slice(None) for a, n in enumerate(shape))
        base_grid = np.zeros(shape, dtype=bool)
        base_grid[sl] = True
        base = np.flatnonzero(base_grid & V)
        if not base.size:
            continue
        offs = []
        for bits in range(1 << d):
            offs.append(sum(strides[axes[b]] for b in range(d) if bits >> b & 1))
        C = base[:, None] + np.array(offs)[None, :]
        ok = valid[C].all(axis=1)
        if same is not None:
            ok &= (same[C] == same[C[:, :1]]).all(axis=1)
        out.append(C[ok])
    return np.concatenate(out) if out else np.zeros((0, 1 << d), dtype=np.int64)


def _coarse_faces(valid: np.ndarray, same: np.ndarray, eshape, d: int) -> np.ndarray:
    """The valid d-faces of the extended actuated grid taken at every other sample (A(2h)).

    Along each axis the ghost layers and every other real sample (the first, third, ...)
    are kept; returns flat indices of the extended grid, as :func:`_faces`.
    """
    keep = []
    for n in eshape:
        idx = list(range(1, n - 1, 2))
        keep.append(np.array([0, *idx, n - 1]) if n > 2 else np.arange(n))
    sub = np.arange(int(np.prod(eshape))).reshape(eshape)[np.ix_(*keep)]
    cshape = sub.shape
    flat = sub.ravel()
    Fl = _faces(valid[flat], same[flat], cshape, d)
    return flat[Fl]


def _rasterise(simp: np.ndarray, owner: np.ndarray, lower, cell: float, shape) -> tuple[np.ndarray, np.ndarray]:
    """Cells whose centre lies in one of the simplices (M, d+1, d); each reached cell's owner sample."""
    d = simp.shape[2]
    mask = np.zeros(shape, dtype=bool)
    own = np.full(shape, -1, dtype=np.int64)
    if not simp.shape[0]:
        return mask, own
    T = np.transpose(simp[:, 1:, :] - simp[:, :1, :], (0, 2, 1))  # (M, d, d) columns v_i - v_0
    det = np.linalg.det(T)
    scale = np.prod(np.abs(simp[:, 1:, :] - simp[:, :1, :]).max(axis=2), axis=1)
    keep = np.abs(det) > 1e-12 * np.where(scale > 0, scale, 1.0)
    simp, T, owner = simp[keep], T[keep], owner[keep]
    if not simp.shape[0]:
        return mask, own
    Tinv = np.linalg.inv(T)
    lo = np.floor((simp.min(axis=1) - lower) / cell - 0.5).astype(np.int64) + 1  # first centre >= min
    hi = np.floor((simp.max(axis=1) - lower) / cell - 0.5).astype(np.int64)  # last centre <= max
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, np.array(shape) - 1)
    w = np.maximum(hi - lo + 1, 0)
    cnt = np.prod(w, axis=1)
    sel = np.flatnonzero(cnt > 0)
    csum = np.cumsum(cnt[sel])
    chunk = 2_000_000
    start = 0
    eps = 1e-9
    while start < sel.size:
        base = int(csum[start - 1]) if start else 0
        stop = max(int(np.searchsorted(csum, base + chunk, side="right")), start + 1)
        ids = np.repeat(sel[start:stop], cnt[sel[start:stop]])
        offs = np.repeat(csum[start:stop] - cnt[sel[start:stop]] - base, cnt[sel[start:stop]])
        local = np.arange(ids.size) - offs
        idx = np.empty((ids.size, d), dtype=np.int64)
        rem = local
        for a in range(d - 1, -1, -1):
            idx[:, a] = lo[ids, a] + rem % w[ids, a]
            rem = rem // w[ids, a]
        p = lower + cell * (idx + 0.5)
        lam = np.einsum("nij,nj->ni", Tinv[ids], p - simp[ids, 0, :])
        inside = (lam >= -eps).all(axis=1) & (lam.sum(axis=1) <= 1 + eps)
        hit = tuple(idx[inside].T)
        mask[hit] = True
        own[hit] = owner[ids[inside]]
        start = stop
    return mask, own


def _extend(A, lower, upper, shape):
    """The actuated grid with a ghost layer on every face of the box.

    The grid is cell-centred: its outer samples lie half a step inside the sampled
    limits, so the faces between samples miss a half-cell strip along the box. A ghost
    sample sits on the limit itself (its task point is extrapolated where the map is
    smooth, else solved there, seeded by the sample next to it, ``src``).

    Returns:
        ``(A, src, inner, ghost, shape)`` of the extended grid (flat, C order); ``inner`` is
        the sample one step further inside from ``src`` (a secant predictor for the ghost).
    """
    k = len(shape)
    X = A.reshape(*shape, k)
    Ix = np.arange(A.shape[0]).reshape(shape)
    G = np.zeros(shape, dtype=bool)
    for ax in range(k):
        lo_l, hi_l = np.take(X, [0], axis=ax).copy(), np.take(X, [-1], axis=ax).copy()
        lo_l[..., ax], hi_l[..., ax] = lower[ax], upper[ax]
        X = np.concatenate([lo_l, X, hi_l], axis=ax)
        Ix = np.concatenate([np.take(Ix, [0], axis=ax), Ix, np.take(Ix, [-1], axis=ax)], axis=ax)
        G = np.concatenate(
            [np.ones_like(np.take(G, [0], axis=ax)), G, np.ones_like(np.take(G, [-1], axis=ax))], axis=ax
        )
    ext = tuple(n + 2 for n in shape)
    e = np.stack(np.unravel_index(np.arange(int(np.prod(ext))), ext), -1) - 1
    n = np.array(shape)
    r = np.clip(e, 0, n - 1)
    inner = np.ravel_multi_index(tuple(np.clip(2 * r - e, 0, n - 1).T), shape)
    return X.reshape(-1, k), Ix.ravel(), inner, G.ravel(), ext


def _outer_edge(mask: np.ndarray) -> np.ndarray:
    """Cells with an axis neighbour outside the mask."""
    out = np.zeros_like(mask)
    for ax in range(mask.ndim):
        a = [slice(None)] * mask.ndim
        b = [slice(None)] * mask.ndim
        a[ax], b[ax] = slice(0, -1), slice(1, None)
        out[tuple(a)] |= ~mask[tuple(b)]
        out[tuple(b)] |= ~mask[tuple(a)]
    return out


def _band(mask: np.ndarray) -> tuple[int, int]:
    """(reached cells with an unreached axis neighbour, unreached cells with a reached one)."""
    inner = np.zeros_like(mask)
    outer = np.zeros_like(mask)
    for ax in range(mask.ndim):
        a = [slice(None)] * mask.ndim
        b = [slice(None)] * mask.ndim
        a[ax], b[ax] = slice(0, -1), slice(1, None)
        ma, mb = mask[tuple(a)], mask[tuple(b)]
        inner[tuple(a)] |= ma & ~mb
        inner[tuple(b)] |= mb & ~ma
        outer[tuple(a)] |= ~ma & mb
        outer[tuple(b)] |= ~mb & ma
    # a reached cell on the grid's own edge has unreached space beyond it
    for ax in range(mask.ndim):
        for end in (0, -1):
            sel = tuple(end if i == ax else slice(None) for i in range(mask.ndim))
            inner[sel] |= mask[sel]
    return int(inner.sum()), int(outer.sum())


def occupancy(
    P: np.ndarray,
    valid: np.ndarray,
    shape: tuple[int, ...],
    *,
    pieces: np.ndarray,
    sides: np.ndarray | None = None,
    near_stop: np.ndarray | None = None,
    Q: np.ndarray | None = None,
    reach=None,
    cells: int | None = None,
    frame_of: Occupancy | None = None,
    A: np.ndarray | None = None,
    lower_a=None,
    upper_a=None,
    ghost=None,
    J: np.ndarray | None = None,
) -> list[Occupancy] | None:
    """The occupancy of each piece of the workspace, on one task grid.

    Args:
        P: (N, d) task points of the samples (m), d = 2 or 3.
        valid: (N,) samples usable as corners (solved, no parallel singularity).
        shape: Actuated grid shape (N = prod(shape), C order).
        pieces: (N,) piece label of each sample (0: none, 1.. pieces).
        sides: (N,) sign of det J_c,p (0 when not square): corners of one face agree.
        near_stop: (N,) samples next to where the continuation stopped (inverse
            kinematics seeds).
        Q: (N, nq) solved configurations (seeds), with ``reach``.
        reach: A :class:`pkm.analysis.reach.Reach`, or None (no step 2).
        cells: Task cells across the largest extent of the points (default from the grid).
        frame_of: Reuse the grid (lower corner, cell, shape) of this occupancy.
        A: (N, k) actuated values of the samples; ``lower_a``, ``upper_a`` the box.
        ghost: ``ghost(sample, actuated, inner) -> point or None``: the task point at
            actuated values on the box next to a sample (solved from it, same assembly
            mode; ``inner`` the sample one step further inside).
        J: (N, d, k) Jacobian of the task points (the task's translational rows) per
            actuated rate, for the ghost points where the map is smooth.

    Returns:
        One :class:`Occupancy` per piece (index = label - 1), all on the same grid,
        or None when d is not 2 or 3, there are fewer actuated axes than d or no
        valid point.
    """
    N, d = P.shape
    k = len(shape)
    if d not in (2, 3) or k < d:
        return None
    ok = valid & np.isfinite(P).all(axis=1)
    if not ok.any():
        return None
    labels = np.where(ok, pieces, 0)
    sd = np.zeros(N) if sides is None else np.where(np.isfinite(sides), sides, 0.0)
    if A is None or ghost is None:
        raise ValueError("occupancy needs the actuated values A and the ghost solver")
    Ae, src, inner, gh, eshape = _extend(A, lower_a, upper_a, shape)
    Pe = np.where(ok[src][:, None], P[src], np.nan)
    oke = ok[src].copy()
    labe = labels[src]
    sde = sd[src]
    # ghost points: a quadratic through P(src), its derivative J (src) and P(inner) where the map is
    # smooth there (the curvature term small), else solved on the box
    g_idx = np.flatnonzero(gh & oke)
    exact = np.ones(g_idx.size, dtype=bool)
    if J is not None and g_idx.size:
        s0, s1 = src[g_idx], inner[g_idx]
        usable = ok[s1] & (s1 != s0) & np.isfinite(J[s0]).all(axis=(1, 2))
        dA = A[s1] - A[s0]
        g = np.einsum("nij,nj->ni", np.where(np.isfinite(J[s0]), J[s0], 0.0), dA)
        chord = P[s1] - P[s0]
        c = chord - g
        small = np.linalg.norm(c, axis=1) <= GHOST_CURVATURE * np.linalg.norm(chord, axis=1)
        quad = usable & small
        Pe[g_idx[quad]] = P[s0[quad]] - 0.5 * g[quad] + 0.25 * c[quad]
        exact = ~quad
    for n in g_idx[exact]:
        p = ghost(int(src[n]), Ae[n], int(inner[n]))
        if p is None:
            oke[n] = False
        else:
            Pe[n] = p
    same = labe * 3 + (np.sign(sde).astype(np.int64) + 1)
    F = _faces(oke, same, eshape, d)
    if frame_of is not None:
        lower, cell, gshape = frame_of.lower, frame_of.cell, frame_of.mask.shape
    else:
        pts = P[ok]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        ext = float(max(hi - lo)) or 1e-3
        n = cells or int(np.clip(CELLS_PER_SAMPLE[d] * max(shape), MIN_CELLS[d], MAX_CELLS[d]))
        cell = ext / n
        pad = 0.5 * (hi - lo) + 2 * cell if near_stop is not None and near_stop.any() else np.full(d, 2 * cell)
        lower = lo - pad
        gshape = tuple(int(math.ceil((hi[a] + pad[a] - lower[a]) / cell)) for a in range(d))
    # samples where the forward samples leave the boundary undecided: next to a stop of the continuation,
    # or corners of a face whose image is much larger than the typical one (the map is stretched there,
    # e.g. next to a parallel singularity, and its sampled image under-resolved)
    undecided = np.zeros(N, dtype=bool) if near_stop is None else near_stop.copy()
    if F.shape[0]:
        PF = Pe[F]
        diam = (PF.max(axis=1) - PF.min(axis=1)).max(axis=1)
        big = diam > STRETCH * float(np.median(diam))
        undecided[np.unique(src[F[big]])] = True
    pattern = _simplex_pattern(d)
    Fc = _coarse_faces(oke, same, eshape, d)
    budget = MAX_IK
    out = []
    for lab in range(1, int(labels.max()) + 1):
        Fl = F[labe[F[:, 0]] == lab]
        simp = np.concatenate([Pe[Fl[:, list(s)]] for s in pattern]) if Fl.size else np.zeros((0, d + 1, d))
        owner = np.concatenate([src[Fl[:, 0]] for _ in pattern]) if Fl.size else np.zeros(0, dtype=np.int64)
        mask, own = _rasterise(simp, owner, lower, cell, gshape)
        # an isolated solved sample (no valid face) still reaches its own cell
        lone = np.flatnonzero(labels == lab)
        idx = np.floor((P[lone] - lower) / cell).astype(np.int64)
        inb = ((idx >= 0) & (idx < np.array(gshape))).all(axis=1)
        fresh = ~mask[tuple(idx[inb].T)]
        tgt = tuple(idx[inb][fresh].T)
        mask[tgt] = True
        own[tgt] = lone[inb][fresh]
        n_fwd = int(mask.sum())
        fwd = mask.copy()
        n_ik, tried, exhausted = 0, 0, False
        if reach is not None and Q is not None:
            n_ik, tried, exhausted, untested = _grow(mask, own, Q, sides, reach, lower, cell, undecided, budget)
            budget -= tried
        else:  # no inverse kinematics (a configuration space that is not a vector space): undecided cells
            seeds = np.argwhere(mask & (own >= 0) & _outer_edge(mask))
            seeds = seeds[undecided[own[tuple(seeds.T)]]]
            untested = int(seeds.shape[0])
            exhausted = untested > 0
        n_in, n_out = _band(mask)
        coarse, _ = _rasterise(simp, owner, lower, 2 * cell, tuple((n + 1) // 2 for n in gshape))
        resolution = abs(n_fwd * cell**d - float(coarse.sum()) * (2 * cell) ** d)
        # the actuated grid's own discretisation (faces are straight chords of a curved image): the same
        # measure from every other actuated sample, A(2h); the chord error falls as h^2, so
        # A(h) - A(2h) ~ 3 (A - A(h)) (Richardson)
        Flc = Fc[labe[Fc[:, 0]] == lab] if Fc.size else Fc
        simc = np.concatenate([Pe[Flc[:, list(s)]] for s in pattern]) if Flc.size else np.zeros((0, d + 1, d))
        ownc = np.zeros(simc.shape[0], dtype=np.int64)
        same_cells = np.zeros_like(mask)  # counted alike in A(h) and A(2h)
        same_cells[tgt] = True  # isolated samples
        same_cells |= mask & ~fwd  # the cells inverse kinematics reached (decided by it, not by the faces)
        if reach is not None and Q is not None:  # and those it decides: owned by an undecided sample
            same_cells |= mask & (own >= 0) & undecided[np.maximum(own, 0)]
        if d == 3:  # on the task grid twice as coarse (1/8 of the cells: overlapping faces of k > 3 actuators)
            fine_c = coarse | _down(same_cells)
            maskc, _ = _rasterise(simc, ownc, lower, 2 * cell, coarse.shape)
            diff = (float(fine_c.sum()) - float((maskc | _down(same_cells)).sum())) * (2 * cell) ** d
        else:
            maskc, _ = _rasterise(simc, ownc, lower, cell, gshape)
            diff = (float(mask.sum()) - float((maskc | same_cells).sum())) * cell**d
        chord = abs(diff) * (1.0 / 3.0 if RICHARDSON else CHORD_FRACTION)
        corr = diff / 3.0 if RICHARDSON else 0.0
        err = resolution + chord + (3.0 * math.sqrt((n_in + n_out) / 12.0) + untested) * cell**d
        out.append(
            Occupancy(
                np.asarray(lower, float), float(cell), mask, float(err), n_fwd, n_ik, tried, exhausted, corr, chord
            )
        )
    return out


def _down(mask: np.ndarray) -> np.ndarray:
    """A mask on the grid of cells twice as large (a cell set where any of its children is)."""
    pad = [(0, n % 2) for n in mask.shape]
    m = np.pad(mask, pad)
    shape = [x for n in m.shape for x in (n // 2, 2)]
    return np.asarray(m.reshape(shape).any(axis=tuple(range(1, 2 * mask.ndim, 2))))


def _grow(mask, own, Q, sides, reach, lower, cell, undecided, budget: int):
    """Step 2: reach undecided cells beyond the reached ones by inverse kinematics (in place)."""
    d = mask.ndim
    gshape = np.array(mask.shape)
    qcell: dict[tuple, tuple[np.ndarray, float]] = {}  # a cell's solved q and its mode sign
    seeds = np.argwhere(mask & (own >= 0) & _outer_edge(mask))
    seeds = seeds[undecided[own[tuple(seeds.T)]]]
    queue: deque = deque()
    tried: set = set()
    steps = [np.eye(d, dtype=np.int64)[a] * s for a in range(d) for s in (1, -1)]
    for c in map(tuple, seeds):
        for st in steps:
            nb = tuple(np.add(c, st))
            if all(0 <= nb[a] < gshape[a] for a in range(d)) and not mask[nb] and nb not in tried:
                tried.add(nb)
                queue.append((nb, c))
    reached = 0
    n = 0
    while queue and n < budget:
        c, src = queue.popleft()
        if mask[c]:
            continue
        got = qcell.get(src)
        if got is None:
            s = int(own[src])
            seed = Q[s]
            sign = float(sides[s]) if sides is not None else 0.0
        else:
            seed, sign = got  # reach.mode(seed)[0], kept by reach.solve
        n += 1
        q = reach.solve(lower + cell * (np.array(c) + 0.5), seed, sign)
        if q is None:
            continue
        mask[c] = True
        qcell[c] = (q, reach.last_sign)
        reached += 1
        for st in steps:
            nb = tuple(np.add(c, st))
            if all(0 <= nb[a] < gshape[a] for a in range(d)) and not mask[nb] and nb not in tried:
                tried.add(nb)
                queue.append((nb, c))
    untested = sum(1 for c, _ in queue if not mask[c])
    return reached, n, bool(untested), untested
