"""Singularities of a closed-loop robot, classified from its Jacobians.

- **parallel** (type 2): the passive constraint Jacobian J_c,p (constraint rows
  x passive joints, from ``robot.constraint_jacobian``) loses rank below its
  generic rank r over the samples, i.e. sigma_r / sigma_1 <= tol: the passive
  joints can move with the actuators locked. The generic rank (not the column
  count) is used, so idle motions (a rod spinning between two ball joints) are
  not singularities. ``robot.jacobian`` raising SingularityError("parallel")
  also counts.
- **serial** (type 1): the task Jacobian J loses rank (1/kappa <= tol) while
  J_c,p keeps its rank: some task direction cannot be produced.

Distances (dimensionless, 0 at the singularity): ``parallel`` = sigma_r /
sigma_1 of J_c,p, ``serial`` = 1/kappa of J, on every sample whatever the shape
of J. Loci on a grid (:func:`locus_pairs`): between neighbouring solved samples
where det J changes sign (square J), at samples where a distance passes a minimum
near zero along an axis (any shape), and at the continuation's refused steps
across a parallel singularity (det J_c,p changed sign).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkm.analysis.conditioning import kappa_of, task_jacobian
from pkm.core.task import Task
from pkm.errors import SingularityError

__all__ = [
    "DEFAULT_TOL",
    "KINDS",
    "SampleClasses",
    "classify",
    "classify_samples",
    "locus_pairs",
    "locus_points",
    "passive_distances",
]

#: Distances at or below this are singular.
DEFAULT_TOL = 1e-8
#: Kind labels, in code order 0, 1, 2.
KINDS = ("none", "serial", "parallel")


def _passive_svals(robot, Q: np.ndarray, idx: np.ndarray) -> np.ndarray:
    pas = np.asarray(robot.passive_idx_v, dtype=int)
    if pas.size == 0 or idx.size == 0:
        return np.zeros((idx.size, 0))
    batch = getattr(robot, "constraint_jacobians", None)
    if batch is not None:  # the core's batch of constraint_jacobian (the same numbers)
        return np.linalg.svd(batch(Q[idx])[:, :, pas], compute_uv=False)
    J0 = robot.constraint_jacobian(Q[idx[0]])
    stack = np.empty((idx.size, J0.shape[0], pas.size))
    cj = robot.constraint_jacobian
    for n, k in enumerate(idx):
        stack[n] = cj(Q[k])[:, pas]
    return np.linalg.svd(stack, compute_uv=False)


def passive_distances(robot, Q: np.ndarray, mask: np.ndarray, tol: float = DEFAULT_TOL) -> tuple[np.ndarray, int]:
    """Distance to a parallel singularity at the configurations ``Q[mask]``, and the generic rank.

    Returns:
        ``(d, r)``: d (N,) = sigma_r / sigma_1 of J_c,p (nan off the mask; inf
        when the robot has no passive joints or no closures), r the generic
        (largest sampled) rank of J_c,p.
    """
    idx = np.flatnonzero(mask)
    d = np.full(Q.shape[0], np.nan)
    s = _passive_svals(robot, Q, idx)
    if s.shape[1] == 0 or not np.any(s[:, 0] > 0):
        d[idx] = np.inf
        return d, 0
    rel = s / np.where(s[:, :1] > 0, s[:, :1], 1.0)
    r = int(np.max(np.sum(rel > tol, axis=1)))
    if r == 0:
        d[idx] = np.inf
        return d, 0
    d[idx] = np.where(s[:, 0] > 0, rel[:, r - 1], 0.0)
    return d, r


@dataclass(frozen=True)
class SampleClasses:
    """Classification of samples.

    Attributes:
        kind: (N,) codes into :data:`KINDS`; -1 where not solved.
        serial_distance: (N,) 1/kappa of J (nan where not solved).
        parallel_distance: (N,) sigma_r / sigma_1 of J_c,p.
        passive_rank: Generic rank r of J_c,p.
    """

    kind: np.ndarray
    serial_distance: np.ndarray
    parallel_distance: np.ndarray
    passive_rank: int

    def counts(self) -> dict:
        """Number of singular samples by kind."""
        return {k: int(np.sum(self.kind == i)) for i, k in enumerate(KINDS) if k != "none"}


def classify_samples(
    kappa: np.ndarray,
    core_parallel: np.ndarray,
    parallel_distance: np.ndarray,
    passive_rank: int,
    mask: np.ndarray,
    tol: float = DEFAULT_TOL,
) -> SampleClasses:
    """Classify samples from their kappa, the core's parallel flags and the passive distances."""
    with np.errstate(divide="ignore"):
        ser = np.where(mask, 1.0 / np.asarray(kappa, float), np.nan)
    par = np.where(mask, np.where(core_parallel, 0.0, parallel_distance), np.nan)
    kind = np.full(kappa.shape, -1, dtype=np.int8)
    kind[mask] = 0
    kind[mask & (ser <= tol)] = 1
    kind[mask & (par <= tol)] = 2  # parallel wins
    return SampleClasses(kind, ser, par, passive_rank)


def classify(
    robot,
    q,
    frame: str,
    reference: str = "world",
    rows="xy",
    tol: float = DEFAULT_TOL,
    passive_rank: int | None = None,
    length: float | None = None,
) -> dict:
    """Classify one closed configuration q.

    Args:
        robot: A loaded robot.
        q: A closed configuration (Pinocchio order).
        frame: Task frame of the Jacobian, as ``robot.jacobian`` takes it.
        reference: Frame the task is measured in (or ``"world"``).
        rows: Task rows, as :func:`pkm.core.task.parse_axes` takes them (``"x,y,rz"``, ``"xy"``, ...).
        tol: Distances at or below this are singular.
        passive_rank: Generic rank of J_c,p; default nv minus the robot's
            mobility (the rank of the constraint Jacobian, which J_c,p has when
            the actuators lock every motion but idle ones).
        length: Characteristic length (m) scaling the angular rows (:class:`pkm.core.task.Task`).

    Returns:
        ``{"kind": "none" | "serial" | "parallel", "serial_distance": float,
        "parallel_distance": float}``.
    """
    q = robot.check_q(q)
    if passive_rank is None:
        mob = getattr(robot, "mobility", len(robot.actuated))
        passive_rank = min(robot.model.nv - int(mob), len(robot.passive_idx_v))
    r = int(passive_rank)
    s = _passive_svals(robot, q[None], np.array([0]))
    pd = float(s[0, r - 1] / s[0, 0]) if r > 0 and s.shape[1] and s[0, 0] > 0 else (np.inf if r == 0 else 0.0)
    try:
        J = task_jacobian(robot, q, Task(frame, reference, rows, length))
        sd = float(1.0 / kappa_of(J))
    except SingularityError:
        pd, sd = 0.0, np.nan
    kind = "parallel" if pd <= tol else ("serial" if sd <= tol else "none")
    return {"kind": kind, "serial_distance": sd, "parallel_distance": pd}


def _axis_pairs(shape):
    """(a, b) index slices of neighbouring samples along each axis."""
    for ax in range(len(shape)):
        a = tuple(slice(0, -1) if i == ax else slice(None) for i in range(len(shape)))
        b = tuple(slice(1, None) if i == ax else slice(None) for i in range(len(shape)))
        yield a, b


def _v_minima(dist: np.ndarray, ok: np.ndarray, shape) -> np.ndarray:
    """Samples where a distance passes a minimum near zero along an axis: d(b) <= d(a), d(c) for its two
    neighbours a, c and d(b) <= (d(a) + d(c)) / 4 (a distance |t - t0| crossing zero between the samples
    gives at most a quarter of the neighbours' sum; a smooth minimum away from zero gives more)."""
    D = np.where(ok, dist, np.nan).reshape(shape)
    idx = np.arange(D.size).reshape(shape)
    out = []
    for ax in range(len(shape)):
        if shape[ax] < 3:
            continue
        a = tuple(slice(0, -2) if i == ax else slice(None) for i in range(len(shape)))
        b = tuple(slice(1, -1) if i == ax else slice(None) for i in range(len(shape)))
        c = tuple(slice(2, None) if i == ax else slice(None) for i in range(len(shape)))
        da, db, dc = D[a], D[b], D[c]
        with np.errstate(invalid="ignore"):
            hit = (db <= da) & (db <= dc) & (db <= 0.25 * (da + dc)) & np.isfinite(da + db + dc)
        out.append(idx[b][hit])
    return np.unique(np.concatenate(out)) if out else np.zeros(0, dtype=np.int64)


def _fold_pairs(dist: np.ndarray, status: np.ndarray, shape, solved_code: int, boundary_code: int):
    """Where the continuation stopped at a fold of the forward map (a parallel singularity bounding the
    branch): a solved sample b next to a boundary sample c, with a solved a before b on the same line and
    the distance falling towards c. Near a fold the squared distance is linear in the actuated values, so
    its zero is extrapolated at t = d_b^2 / (d_a^2 - d_b^2) steps beyond b; a locus when t <= 1.

    Returns:
        ``(pairs (m, 2) of (b, c), t (m,))``.
    """
    idx = np.arange(status.size).reshape(shape)
    st = status.reshape(shape)
    D = dist.reshape(shape)
    pairs, ts = [], []
    for ax in range(len(shape)):
        if shape[ax] < 3:
            continue
        for sign in (1, -1):

            def sl(k, ax=ax, sign=sign):
                cut = slice(k, shape[ax] - 2 + k) if sign > 0 else slice(2 - k, shape[ax] - k)
                return tuple(cut if i == ax else slice(None) for i in range(len(shape)))

            a, b, c = sl(0), sl(1), sl(2)
            ok = (st[a] == solved_code) & (st[b] == solved_code) & (st[c] == boundary_code)
            da, db = D[a], D[b]
            with np.errstate(invalid="ignore", divide="ignore"):
                t = db**2 / (da**2 - db**2)
                hit = ok & np.isfinite(t) & (da > db) & (t >= 0) & (t <= 1)
            pairs.append(np.stack([idx[b][hit], idx[c][hit]], -1))
            ts.append(t[hit])
    if not pairs:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0)
    return np.concatenate(pairs), np.concatenate(ts)


def locus_pairs(
    J: np.ndarray,
    classes: SampleClasses,
    shape: tuple[int, ...],
    crossed: np.ndarray | None = None,
    status: np.ndarray | None = None,
    codes: tuple[int, int] = (1, 2),
) -> dict:
    """Singular loci on a grid, as pairs of sample indices and the fraction of the way from the first
    to the second where the locus lies.

    - **square task J**: neighbouring solved samples between which det J changes sign,
      attributed to the kind whose distance is smaller there (midway);
    - **any shape**: samples where a distance (serial: 1/kappa of J; parallel:
      sigma_r/sigma_1 of J_c,p) passes a minimum near zero along an axis (a pair (b, b));
    - **parallel**: the continuation's refused steps across a parallel singularity
      (det J_c,p changed sign, ``crossed``, midway), and the folds where it stopped
      (``status`` given: the parallel distance falling to zero within the step, :func:`_fold_pairs`).

    Returns:
        ``{"serial": (pairs (k, 2), t (k,)), "parallel": (pairs, t)}``.
    """
    ok = classes.kind >= 0
    found: dict[str, list] = {"serial": [], "parallel": []}
    ids = np.arange(ok.size).reshape(shape)

    def add(kind, pairs, t=None):
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        found[kind].append((pairs, np.full(pairs.shape[0], 0.5) if t is None else np.asarray(t, float)))

    if J.shape[-1] == J.shape[-2]:
        det_flat = np.full(J.shape[0], np.nan)
        det_flat[ok] = np.linalg.det(np.where(np.isfinite(J[ok]), J[ok], 0.0))
        det = det_flat.reshape(shape)
        okg = ok.reshape(shape)
        ser = classes.serial_distance.reshape(shape)
        par = classes.parallel_distance.reshape(shape)
        for a, b in _axis_pairs(shape):
            cross = okg[a] & okg[b] & (np.sign(det[a]) * np.sign(det[b]) < 0)
            if not cross.any():
                continue
            pairs = np.stack([ids[a][cross], ids[b][cross]], -1)
            is_par = np.minimum(par[a][cross], par[b][cross]) < np.minimum(ser[a][cross], ser[b][cross])
            add("parallel", pairs[is_par])
            add("serial", pairs[~is_par])
    else:
        v = _v_minima(classes.serial_distance, ok, shape)
        add("serial", np.stack([v, v], -1))
    pd = classes.parallel_distance
    if np.isfinite(np.where(ok, pd, np.nan)).any():
        v = _v_minima(pd, ok & np.isfinite(pd), shape)
        add("parallel", np.stack([v, v], -1))
        if status is not None:
            add("parallel", *_fold_pairs(np.where(ok, pd, np.nan), status, shape, *codes))
    if crossed is not None and len(crossed):
        add("parallel", crossed)
    out = {}
    for k, got in found.items():
        if not got:
            out[k] = (np.zeros((0, 2), dtype=np.int64), np.zeros(0))
            continue
        pairs = np.concatenate([p for p, _ in got])
        t = np.concatenate([t for _, t in got])
        first = np.sort(np.unique(pairs, axis=0, return_index=True)[1]) if pairs.size else np.zeros(0, dtype=int)
        out[k] = (pairs[first], t[first])
    return out


def locus_points(pairs: dict, points: np.ndarray) -> dict:
    """Coordinates of loci: ``p_i + t (p_j - p_i)`` for each pair (i, j) (the end that exists where the
    other is nan)."""
    out = {}
    for k, (pr, t) in pairs.items():
        a, b = points[pr[:, 0]], points[pr[:, 1]]
        a = np.where(np.isfinite(a), a, b)
        b = np.where(np.isfinite(b), b, a)
        out[k] = a + t[:, None] * (b - a)
    return out
