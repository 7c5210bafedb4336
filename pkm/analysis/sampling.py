"""Sampling the actuated space of a closed-loop robot: a grid and forward kinematics by continuation.

The grid is cell-centred inside the actuated limits (or user bounds within
them): axis ``k`` has ``n_k`` samples ``lo_k + h_k (i + 1/2)``, so each sample
stands for one cell of volume ``prod h_k`` (m or rad per axis).

Continuation: one sample is solved from the seed (the assembly mode), then
every other sample is solved with ``robot.forward`` warm-started from a solved
neighbour (a flood fill over the grid, runs along one axis first, with a
secant predictor ``2 q_parent - q_grandparent`` when the last two steps are
collinear), so one assembly mode is followed and each solve starts next to
its solution. A sample that does not close from its neighbour, or closes at a
configuration whose passive joints differ from a solved neighbour's by more
than ``max_jump`` (leaving out idle directions, the passive motions the
closures leave free with the actuators locked) and from which that neighbour's actuated values do not
solve back to the neighbour's configuration (another assembly mode, e.g.
where two fronts of the fill meet after going round a branch point of the
forward map), is a *boundary* sample; samples no solved neighbour reaches
are *unreached*. Neither is dropped silently: both are counted and kept in
the status array. Where the passive constraint Jacobian J_c,p (on the constraint
rows) is square, a step whose det J_c,p changes sign would cross a parallel
singularity (into another assembly mode): that sample is a boundary sample too.

Finding the workspace: the first sample is searched near the seed's actuated values
(or the grid centre); when none of those closes, over a coarse sub-grid of the
whole grid (about :data:`SEARCH_SAMPLES` samples) from the same seed. After the fill
stops, up to ``max_restarts`` unreached samples of that sub-grid are tried again
from the seed, each one that closes starting the fill of another connected piece.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pkm.errors import JointLimitError, PkmError, SingularityError, UnreachableError
from pkm.util.text import brief

__all__ = [
    "BOUNDARY",
    "MAX_SAMPLES",
    "SOLVED",
    "UNREACHED",
    "ActuatedGrid",
    "Samples",
    "actuated_grid",
    "continuation",
]

#: Largest number of grid samples (the product of the samples per joint): each costs a
#: forward solve (~0.1 ms on the paper's machine, ~1 ms on a biped leg) and its rows of
#: the result arrays, so larger grids are refused before anything is allocated.
MAX_SAMPLES = 250_000

#: Samples of the coarse sub-grid searched for a first closing sample (and restarts).
SEARCH_SAMPLES = 256

#: Sample status codes.
UNREACHED, SOLVED, BOUNDARY = 0, 1, 2
#: Largest change of any passive coordinate (rad or m) between neighbouring samples
#: accepted as the same assembly mode.
DEFAULT_MAX_JUMP = 0.3


@dataclass(frozen=True)
class ActuatedGrid:
    """A cell-centred grid over the actuated space.

    Attributes:
        names: Actuated joint names, in ``robot.actuated`` order.
        lower, upper: Bounds of each axis (m or rad, the joint's unit).
        axes: Cell-centre values of each axis (tuple of 1-D arrays).
        units: ``"m"`` (prismatic) or ``"rad"`` per axis.
    """

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    axes: tuple[np.ndarray, ...]
    units: tuple[str, ...] = ()

    @property
    def shape(self) -> tuple[int, ...]:
        """Samples per axis."""
        return tuple(a.size for a in self.axes)

    @property
    def steps(self) -> np.ndarray:
        """Cell size per axis (m or rad)."""
        return (self.upper - self.lower) / np.array(self.shape)

    @property
    def cell_volume(self) -> float:
        """Volume of one cell in the actuated space (product of the steps)."""
        return float(np.prod(self.steps))

    @property
    def size(self) -> int:
        """Number of samples."""
        return int(np.prod(self.shape))

    def values(self) -> np.ndarray:
        """All samples, shape ``(size, n_actuated)``, C order (last axis fastest)."""
        mesh = np.meshgrid(*self.axes, indexing="ij")
        return np.stack([m.ravel() for m in mesh], -1)


def _resolution(n, k: int) -> tuple[int, ...]:
    if isinstance(n, (int, np.integer)):
        ns = (n,) * k
    else:
        try:
            ns = tuple(n)
        except TypeError:
            ns = ()
    if (
        isinstance(n, (bool, str))
        or len(ns) != k
        or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 2 <= v <= MAX_SAMPLES for v in ns)
    ):
        raise PkmError(
            f"grid must be an integer in [2, {MAX_SAMPLES}] or {k} such integers (one per actuated joint), "
            f"got {brief(n)}"
        )
    return tuple(int(v) for v in ns)


def actuated_grid(robot, n=50, bounds=None) -> ActuatedGrid:
    """The sampling grid of a robot's actuated space.

    Args:
        robot: A loaded robot (``pkm.load``).
        n: Samples per axis (int, or one int per actuated joint), each >= 2.
        bounds: Optional ``{joint name: (lo, hi)}`` (m or rad) narrowing the
            limits; required for a joint whose limits are infinite. Bounds must
            lie inside the joint's limits.

    Raises:
        PkmError: bad resolution, more than :data:`MAX_SAMPLES` samples, unknown
            joint in ``bounds``, non-finite or empty bounds, or an infinite limit
            without bounds (names the joint).
        JointLimitError: bounds outside the joint's limits.
    """
    names = tuple(robot.actuated)
    if not names:
        raise PkmError(f"{robot.name}: no actuated joints to sample")
    shape = _resolution(n, len(names))
    total = math.prod(shape)
    if total > MAX_SAMPLES:
        raise PkmError(
            f"the grid {' x '.join(map(str, shape))} has {total} samples, more than the limit {MAX_SAMPLES}; "
            "use fewer samples per joint"
        )
    bounds = {} if bounds is None else bounds
    if not isinstance(bounds, dict):
        raise PkmError(f"bounds must be a mapping joint name -> (lo, hi), got {str(bounds)[:80]}")
    unknown = [k for k in bounds if k not in names]
    if unknown:
        raise PkmError(f"bounds name unknown joint(s) {str(unknown)[:80]}; actuated: {', '.join(names)}")
    lo = np.array(robot.lower, float)
    hi = np.array(robot.upper, float)
    for i, name in enumerate(names):
        if name in bounds:
            pair = bounds[name]
            if (
                isinstance(pair, (str, bytes))
                or not hasattr(pair, "__len__")
                or len(pair) != 2
                or not all(
                    isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in pair
                )
            ):
                raise PkmError(f"bounds of joint '{name}' must be two numbers (lo, hi), got {brief(pair)}")
            a, b = float(pair[0]), float(pair[1])
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise PkmError(f"bounds of joint '{name}' must be finite with lo < hi, got ({a}, {b})")
            for v in (a, b):
                if v < lo[i] - 1e-12 or v > hi[i] + 1e-12:
                    raise JointLimitError(name, v, float(lo[i]), float(hi[i]))
            lo[i], hi[i] = a, b
        elif not (math.isfinite(lo[i]) and math.isfinite(hi[i])):
            raise PkmError(
                f"joint '{name}' has infinite limits [{lo[i]}, {hi[i]}]: give its sampling bounds "
                f"(bounds={{'{name}': (lo, hi)}}, CLI --bounds {name} LO HI)"
            )
    axes = tuple(a + (b - a) * (np.arange(k) + 0.5) / k for a, b, k in zip(lo, hi, shape, strict=True))
    units = tuple(
        "m" if robot.model.joints[robot.model.getJointId(n)].shortname().startswith("JointModelP") else "rad"
        for n in names
    )
    return ActuatedGrid(names, lo, hi, axes, units)


@dataclass(frozen=True)
class Samples:
    """Forward kinematics over a grid.

    Attributes:
        grid: The grid.
        actuated: Actuated values of every sample, ``(size, n_actuated)``.
        q: Closed configurations ``(size, nq)``; nan where not solved.
        status: ``(size,)`` of :data:`SOLVED`, :data:`BOUNDARY`, :data:`UNREACHED`.
        start: Index of the sample solved from the seed.
        restarts: Samples solved from the seed after the fill stopped (other
            connected pieces of the workspace).
        side: ``(size,)`` sign of det J_c,p at solved samples (0 where J_c,p is not
            square or the sample is not solved).
        search: What was done to find the workspace: ``near`` (samples tried near the
            start), ``coarse`` (sub-grid samples tried for a first sample, 0 when one
            near the start closed), ``subgrid`` (its shape), ``restart_tries``,
            ``crossings`` (steps refused for crossing a parallel singularity).
        crossed: ``(m, 2)`` the (solved, refused) sample pairs of those steps.
    """

    grid: ActuatedGrid
    actuated: np.ndarray
    q: np.ndarray
    status: np.ndarray
    start: int
    restarts: int
    side: np.ndarray | None = None
    search: dict | None = None
    crossed: np.ndarray | None = None

    @property
    def solved(self) -> np.ndarray:
        """Boolean mask of solved samples."""
        return self.status == SOLVED

    def counts(self) -> dict:
        """Number of samples by status."""
        return {
            "solved": int(np.sum(self.status == SOLVED)),
            "boundary": int(np.sum(self.status == BOUNDARY)),
            "unreached": int(np.sum(self.status == UNREACHED)),
        }


def _neighbours(idx: int, shape, strides):
    """Flat indices of the 2k axis neighbours of flat index idx, with their direction (axis, sign)."""
    out = []
    rem = idx
    for ax, (n, s) in enumerate(zip(shape, strides, strict=True)):
        i = (rem // s) % n
        if i + 1 < n:
            out.append((idx + s, ax, +1))
        if i > 0:
            out.append((idx - s, ax, -1))
    return out


def _euclidean(model) -> bool:
    return model.nq == model.nv and all(model.joints[j].nq == 1 for j in range(1, model.njoints))


def continuation(
    robot, grid: ActuatedGrid, seed=None, *, max_jump: float = DEFAULT_MAX_JUMP, max_restarts: int = 0, progress=None
) -> Samples:
    """Solve ``robot.forward`` at every grid sample by continuation from one seed.

    Args:
        robot: A loaded robot.
        grid: From :func:`actuated_grid`.
        seed: Full configuration (Pinocchio order) picking the assembly mode;
            the first sample solved is the one nearest the seed's actuated
            values. Default: the robot's default seed at the grid centre.
        max_jump: Passive-coordinate change (rad or m) between neighbouring
            samples above which the step is checked by solving back.
        max_restarts: When the fill stops with unreached samples left, how many
            of them to try again from the seed (other connected pieces).
        progress: Optional callable ``progress(done, total)``.

    Returns:
        :class:`Samples`.

    Raises:
        UnreachableError: no sample near the start closes.
        PkmError: malformed seed.
    """
    model = robot.model
    A = grid.values()
    N = A.shape[0]
    shape = grid.shape
    strides = tuple(int(np.prod(shape[k + 1 :])) for k in range(len(shape)))
    Q = np.full((N, model.nq), np.nan)
    status = np.zeros(N, dtype=np.int8)
    parent = np.full(N, -1, dtype=np.int64)
    act_q = np.array([model.joints[model.getJointId(n)].idx_q for n in robot.actuated])
    euclid = _euclidean(model)
    if euclid:  # passive coordinates, and which of them are angles (differences wrapped to (-pi, pi])
        passive = np.setdiff1d(np.arange(model.nq), act_q)
        angle = np.zeros(model.nq, dtype=bool)
        for j in range(1, model.njoints):
            if not model.joints[j].shortname().startswith("JointModelP"):
                angle[model.joints[j].idx_q] = True
        angle_p = angle[passive]
    else:
        passive = np.asarray(robot.passive_idx_v, dtype=int)
    seed_q = None if seed is None else robot.check_q(seed)

    def delta(qa, qb):
        """Passive change from qb to qa (rad or m), angles wrapped."""
        if euclid:
            d = qa[passive] - qb[passive]
            return np.where(angle_p, (d + np.pi) % (2 * np.pi) - np.pi, d)
        return pin.difference(model, qb, qa)[passive]

    pas_v = np.asarray(robot.passive_idx_v, dtype=int)

    def idle_free(d, qref):
        """d without its component along the idle directions at qref (passive motions with the actuators
        locked that the closures leave free, e.g. a rod spinning between two ball joints): a change
        there is no change of assembly mode."""
        if not robot.constraint_models:
            return d
        Jp = robot.constraint_jacobian(qref)[:, pas_v]
        _, sv, Vt = np.linalg.svd(Jp, full_matrices=True)
        rank = int(np.sum(sv > 1e-8 * sv[0])) if sv.size and sv[0] > 0 else 0
        N = Vt[rank:]
        return d - N.T @ (N @ d) if N.shape[0] else d

    if euclid:  # the hot checks on Python floats (the same IEEE operations as numpy's, element by element)
        pas_angle = tuple(zip(passive.tolist(), angle_p.tolist(), strict=True))
        all_angle = angle.tolist()
    two_pi = 2 * np.pi

    def far(qa, qb):
        """Passive change from qb to qa beyond ``max_jump`` (rad or m), idle directions left out."""
        if euclid:
            la, lb = qa.tolist(), qb.tolist()
            for i, ang in pas_angle:
                d = la[i] - lb[i]
                if ang:
                    d = (d + np.pi) % two_pi - np.pi
                if not abs(d) <= max_jump:
                    break
            else:
                return False  # float(np.abs(delta(qa, qb)).max()) <= max_jump
        d = delta(qa, qb)
        if float(np.abs(d).max()) <= max_jump:
            return False
        return float(np.abs(idle_free(d, qb)).max()) > max_jump

    def predict(qp, qg):
        """Secant predictor qp + (qp - qg) (angles wrapped)."""
        if euclid:
            out = []
            for x, y, ang in zip(qp.tolist(), qg.tolist(), all_angle, strict=True):
                d = x - y
                out.append(x + ((d + np.pi) % two_pi - np.pi if ang else d))
            return np.array(out)
        return pin.integrate(model, qp, pin.difference(model, qg, qp))

    def solve(a, s, restarts=None):
        try:
            return robot.forward(a, seed=s, restarts=restarts)
        except (UnreachableError, SingularityError, JointLimitError):
            return None

    # J_c,p on the constraint rows: when square, the sign of its determinant tells the two sides of a
    # parallel singularity apart
    crows = np.asarray(getattr(robot, "constraint_rows", np.arange(robot.residual_size)), dtype=int)
    square = bool(robot.constraint_models) and pas_v.size > 0 and crows.size == pas_v.size
    side = np.zeros(N)
    sides: list = [0.0] * N

    block = np.ix_(crows, pas_v)  # J_c,p's rows and columns, indexed once (the same entries every call)

    def sign_of(q) -> float:
        if not square:
            return 0.0
        return float(np.sign(np.linalg.det(robot.constraint_jacobian(q)[block])))

    # start: the sample nearest the seed's actuated values (or the centre), then outwards; else a coarse
    # sub-grid of the whole grid
    target = seed_q[act_q] if seed_q is not None else (grid.lower + grid.upper) / 2
    order = np.argsort(np.sum(((A - target) / grid.steps) ** 2, axis=1), kind="stable")
    start = -1
    near = order[: min(16, N)]
    sub, sub_shape = _subgrid(shape)
    coarse = np.setdiff1d(sub, near, assume_unique=False)
    coarse = coarse[np.argsort(np.sum(((A[coarse] - target) / grid.steps) ** 2, axis=1), kind="stable")]
    info: dict = {"near": 0, "coarse": 0, "subgrid": sub_shape, "restart_tries": 0}
    for what, cands in (("near", near), ("coarse", coarse)):
        for k in cands:
            info[what] += 1
            q = solve(A[k], seed_q)
            if q is not None:
                start = int(k)
                break
        if start >= 0:
            break
    if start < 0:
        sg = " x ".join(map(str, info["subgrid"]))
        raise UnreachableError(
            f"{robot.name}: no sample of the grid closes from the {'given' if seed is not None else 'default'} "
            f"seed: tried the {info['near']} samples nearest the "
            f"{'seed' if seed is not None else 'grid centre'} and {info['coarse']} samples of a coarse "
            f"{sg} sub-grid over the whole grid; widen the bounds or give a seed configuration inside the workspace"
        )
    crossings = 0
    crossed: list = []
    done = 0
    total = N
    restarts = 0

    # the fill runs on Python lists (status, parents, solved configurations, sample rows), copied
    # into the arrays when it stops
    st, par, qs, rows = status.tolist(), parent.tolist(), [None] * N, list(A)

    def fill(k0, q0):
        nonlocal done, crossings
        Q[k0], st[k0], qs[k0] = q0, SOLVED, q0
        sides[k0] = sign_of(q0)
        done += 1
        queue: deque[int] = deque()
        for nb, _, _ in _neighbours(k0, shape, strides):
            if st[nb] == UNREACHED and par[nb] < 0:
                par[nb] = k0
                queue.append(nb)
        while queue:
            k = queue.popleft()
            p = par[k]
            qp = qs[p]
            g = par[p]
            s = predict(qp, qs[g]) if g >= 0 and k - p == p - g else qp  # collinear steps: secant
            q = solve(rows[k], s, 0)  # seeded by a solved neighbour: no random restarts (another mode, or none)
            nbs = _neighbours(k, shape, strides)
            if q is not None and square:
                sk = sign_of(q)
                if sk != sides[p]:  # the step crossed a parallel singularity: not the same assembly mode
                    crossings += 1
                    crossed.append((p, k))
                    q = None
            if q is not None and passive.size:
                # same branch as every solved neighbour (not only the one it was seeded from): a large
                # passive change is accepted only when solving back from q returns to that neighbour
                for nb, _, _ in nbs:
                    if st[nb] == SOLVED and far(q, qs[nb]):
                        back = solve(rows[nb], q, 0)
                        gap = None if back is None else float(np.abs(idle_free(delta(back, qs[nb]), qs[nb])).max())
                        if gap is None or gap > 0.1 * max_jump:
                            q = None
                            break
            done += 1
            if progress is not None and done % 256 == 0:
                progress(done, total)
            if q is None:
                st[k] = BOUNDARY
                continue
            Q[k], st[k], qs[k] = q, SOLVED, q
            if square:
                sides[k] = sk
            d = k - p
            for nb, _, _ in nbs:
                if st[nb] == UNREACHED and par[nb] < 0:
                    par[nb] = k
                    if nb - k == d:
                        queue.appendleft(nb)  # keep running straight: the secant predictor applies
                    else:
                        queue.append(nb)
        status[:] = st
        parent[:] = par

    fill(start, q)
    tries = [int(k) for k in sub]
    ti = 0
    while restarts < max_restarts and ti < len(tries):
        k = tries[ti]
        ti += 1
        if status[k] != UNREACHED or parent[k] >= 0:
            continue
        info["restart_tries"] += 1
        q = solve(A[k], seed_q)
        if q is None:
            parent[k] = par[k] = k  # tried; stays unreached
            continue
        restarts += 1
        fill(k, q)
    side[:] = sides
    info["crossings"] = crossings
    if progress is not None:
        progress(total, total)
    Q.setflags(write=False)
    status.setflags(write=False)
    side.setflags(write=False)
    return Samples(grid, A, Q, status, start, restarts, side, info, np.array(crossed, dtype=np.int64).reshape(-1, 2))


def _subgrid(shape) -> tuple[np.ndarray, list[int]]:
    """Flat indices of a coarse sub-grid of about SEARCH_SAMPLES samples over the whole grid, and its shape."""
    m = max(2, int(round(SEARCH_SAMPLES ** (1.0 / len(shape)))))
    picks = [np.unique(np.round(np.linspace(0, n - 1, min(n, m))).astype(int)) for n in shape]
    mesh = np.meshgrid(*picks, indexing="ij")
    return np.ravel_multi_index(tuple(g.ravel() for g in mesh), shape), [p.size for p in picks]
