"""The stacked closure constraints of a robot: one residual, one Jacobian, every row.

Every loop closure contributes all of its rows, always: no row is dropped because
it happened to be zero somewhere (a planar loop closed by a '3d' point has a z row
that is zero only while the loop is planar; a gap out of the plane shows there).

Rows (Pinocchio 4.1 anchor constraints, frames c1 and c2 of the two closure sides):

- '3d' (``PointAnchorConstraintModel``): the position of c2 in c1, m
  (``c1Mc2.translation``); Pinocchio's constraint Jacobian is its exact derivative.
- '6d' (``FrameAnchorConstraintModel``): ``log6(c1Mc2)``, m and rad (linear part
  first). The rotation error is the angle-axis vector: it is continuous up to pi and
  its squared norm (the angle squared) is smooth there except on the cut locus itself.
  Pinocchio's constraint Jacobian is the relative twist of c2 with respect to c1 in
  c1; the exact derivative of ``log6`` is ``Jlog6(c1Mc2) Ad(c2Mc1)`` times it
  (:func:`residual_jacobian` with ``exact=True``). At a closed configuration
  (``c1Mc2`` = identity) both coincide, so velocity-level uses take ``exact=False``.

Sign: both anchor Jacobians are +d(residual)/dq (the Rigid 3D LOCAL one is not, and
is not accepted here).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from pkm.errors import ClosureSpecError

__all__ = [
    "RANK_RTOL",
    "ZERO_ROW_TOL",
    "ConstraintStack",
    "GramWork",
    "PassivePlan",
    "gram_solve",
    "jlog6_rows",
    "passive_plan",
    "zero_rows_vanish",
]

#: Relative singular-value threshold of every rank decision (mobility, idle motions,
#: singularities, pseudo-inverses): singular values <= RANK_RTOL * sigma_max count as 0.
RANK_RTOL = 1e-8

_KINDS = {"PointAnchorConstraintModel": "3d", "FrameAnchorConstraintModel": "6d"}
_RANK2 = RANK_RTOL * RANK_RTOL
_CONSISTENT = 1e-12  # largest |J_p X - B|^2 / |B|^2 of an accepted minimum-norm solve
try:  # LU solves without the Python wrapper of np.linalg.solve (5 us less per call on 12 x 12)
    from numpy.linalg import _umath_linalg

    _solve_m: Any = _umath_linalg.solve
    _solve_v: Any = _umath_linalg.solve1
except (ImportError, AttributeError):  # pragma: no cover - another numpy layout
    _solve_m = _solve_v = np.linalg.solve


def _selector(idx: np.ndarray):
    """A slice for contiguous indices (a view when indexing), else the index array."""
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + int(idx.size))
    return idx


class PassivePlan:
    """Per robot: the index plan of the passive block J_p of the constraint Jacobian
    (immutable, shared by threads; :func:`passive_plan`).

    Attributes:
        cols: The passive columns (a slice when contiguous).
        n: Their number.
        rows, zero: The constraint rows not structurally zero and the others (both None
            when every row is used): callers use ``rows`` only where the ``zero`` rows
            of J are zero at the configuration at hand (:func:`zero_rows_vanish`:
            checked, never assumed).
        m: The number of rows used.
        dual: m <= n: the Gram matrix is J_p J_p^T (the minimum-norm solution of an
            under-determined system) rather than J_p^T J_p.
        gram: J_p has full rank on its smaller side at sampled configurations, so the
            Gram matrix is invertible away from singularities; otherwise (redundant
            rows) callers take the SVD.
    """

    __slots__ = ("cols", "n", "rows", "zero", "m", "dual", "gram")

    def __init__(self, robot):
        self.cols = _selector(robot.passive_idx_v)
        self.n = int(robot.passive_idx_v.size)
        self.zero = robot._zero_sel
        self.rows = robot._row_sel if self.zero is not None else None
        self.m = int(robot.constraint_rows.size if self.zero is not None else robot.residual_size)
        self.dual = self.m <= self.n
        rank = 0
        if self.n and self.m:
            scratch = robot._new_buffers()  # made lazily inside a caller's computation: not its buffers
            for q in robot._sample_configurations():
                J = robot.constraint_jacobian(q, scratch)
                Jp = (J[self.rows] if self.rows is not None else J)[:, self.cols]
                s = np.linalg.svd(Jp, compute_uv=False)
                if s.size and s[0] > 0:
                    rank = max(rank, int(np.sum(s > RANK_RTOL * s[0])))
        self.gram = rank > 0 and rank == min(self.m, self.n)


#: Entries of the structurally zero rows below this (m or rad per rad) count as zero in a
#: passive solve: the SVD would cut them anyway (4e-16 on the planar '6d' loops of the
#: community 5-bar and Delta). The load uses the same threshold to classify the rows.
ZERO_ROW_TOL = 1e-12


def jlog6_rows(cd, J6: np.ndarray) -> np.ndarray:
    """A '6d' closure's exact rows as the forward solver takes them: ``Jlog6(c2Mc1) J_c``
    (:func:`pkm.core.forward._attempt`), ``J6`` its constraint Jacobian J_c (after the
    constraint data ``cd``'s ``calc``). At a relative rotation of pi this is the other side of
    log's cut from :meth:`ConstraintStack.residual_jacobian`'s ``Jlog6(c1Mc2) Ad(c2Mc1)``."""
    return pin.Jlog6(cd.c1Mc2.inverse()).dot(J6)


def zero_rows_vanish(plan: PassivePlan, J: np.ndarray) -> bool:
    """Whether the structurally zero rows of J (``plan.zero``) are zero here, to
    :data:`ZERO_ROW_TOL` (so the passive solve may use ``plan.rows`` only). NaN: False."""
    Z = J[plan.zero]
    return not Z.any() or bool(np.abs(Z).max() <= ZERO_ROW_TOL)


def passive_plan(robot) -> PassivePlan:
    """The robot's :class:`PassivePlan` (made on first use, then kept on the robot)."""
    plan = robot.__dict__.get("_passive_plan")
    if plan is None:
        robot.__dict__["_passive_plan"] = plan = PassivePlan(robot)
    return plan


class GramWork:
    """Per-thread work arrays of :func:`gram_solve` for one passive plan (the Gram matrix
    and a view of its diagonal), so that a forward step allocates no Gram matrix.

    Attributes:
        G: The Gram matrix buffer, k x k (k = min(m, n)).
        diag: A view of its diagonal.
        ones: k ones (``diag.dot(ones)`` is the trace, one call).
    """

    __slots__ = ("G", "diag", "ones")

    def __init__(self, plan: PassivePlan):
        k = min(plan.m, plan.n)
        self.G = np.empty((k, k))
        self.diag = self.G.reshape(-1)[:: k + 1]
        self.ones = np.ones(k)


def gram_solve(
    plan: PassivePlan,
    Jp: np.ndarray,
    B: np.ndarray,
    lam: float = 0.0,
    check: bool = True,
    work: GramWork | None = None,
    b2: float | None = None,
    quiet: bool = False,
):
    """X = J_p^+ B through one factorisation of the Gram matrix of the smaller side of
    J_p (LU), damped by lam: ``J_p^T (J_p J_p^T + lam I)^-1 B`` when
    ``plan.dual`` (the minimum-norm solution), else ``(J_p^T J_p + lam I)^-1 J_p^T B``;
    the one implementation of the passive solve (forward steps and Jacobian passive
    maps). A square J_p without damping is solved directly (one LU of J_p, no Gram
    matrix).

    Args:
        plan: The robot's passive plan (``plan.gram`` true).
        Jp: The passive block (m x n), rows as in ``plan``.
        B: Right-hand side (m,) or (m, k).
        lam: Damping (>= 0).
        check: Test J_p X = B for the minimum-norm solve (below); forward steps, whose
            decrease of the residual is tested anyway, leave it out.
        work: This thread's :class:`GramWork` for ``plan`` (the Gram matrix is written
            there), or None (allocated).
        b2: |B|_F^2 when the caller has it (computed otherwise).
        quiet: The caller runs this inside ``np.errstate(all="ignore")`` already (a
            singular solve gives nan or inf, refused below), so no errstate is entered
            here (2 us a call).

    Returns:
        (X or None, |J_p|_F^2). None where the solve is not finite or, without damping, where |X|_F exceeds
        ``|B|_F sqrt(k) / (RANK_RTOL |J_p|_F)`` (k = min(m, n)): the bound of |J_p^+ B|
        while sigma_min > RANK_RTOL sigma_max, so a larger X is a (near) singular solve;
        and, for the minimum-norm solve, where |J_p X - B| > 1e-6 |B| (rows dependent at
        this configuration: a singular J_p J_p^T whose wrong solve J_p^T filters). The
        caller then takes the SVD with the RANK_RTOL cut.
    """
    m, n = Jp.shape
    vec = B.ndim == 1
    square = lam == 0.0 and m == n
    if square:  # one LU of J_p itself (the unique solution; no Gram matrix)
        jf = Jp.ravel() if Jp.flags.c_contiguous else Jp.reshape(-1)
        scale = float(jf.dot(jf))
        if scale == 0.0:
            return None, 0.0
        if quiet:
            X = (_solve_v if vec else _solve_m)(Jp, B)
        else:
            with np.errstate(all="ignore"):  # a singular J_p gives nan or inf here
                X = (_solve_v if vec else _solve_m)(Jp, B)
    else:
        if work is None:
            work = GramWork(plan)
        Jt = Jp.T
        G = Jp.dot(Jt, out=work.G) if plan.dual else Jt.dot(Jp, out=work.G)
        scale = float(work.diag.dot(work.ones))
        if scale == 0.0:
            return None, 0.0
        if lam > 0.0:
            work.diag += lam
        solve = _solve_v if vec else _solve_m
        if quiet:
            X = Jt.dot(solve(G, B)) if plan.dual else solve(G, Jt.dot(B))
        else:
            with np.errstate(all="ignore"):  # a singular G gives nan or inf here
                X = Jt.dot(solve(G, B)) if plan.dual else solve(G, Jt.dot(B))
    x = X if vec else X.ravel()
    x2 = float(x.dot(x))
    if not math.isfinite(x2):
        return None, scale
    if lam == 0.0:
        if b2 is None:
            b = B if vec else B.ravel()
            b2 = float(b.dot(b))
        if x2 * _RANK2 * scale > b2 * min(m, n):
            return None, scale
        if check and plan.dual and not square:  # dependent rows: J_p^T filters a wrong solve, J_p X = B shows it
            E = Jp.dot(X)
            E -= B
            e = E if vec else E.ravel()
            if float(e.dot(e)) > _CONSISTENT * b2:
                return None, scale
    return X, scale


class ConstraintStack:
    """The closures of one robot as one stacked residual and Jacobian (immutable).

    Attributes:
        models: The Pinocchio constraint models, in sidecar order.
        kinds: '3d' or '6d' per model.
        size: Total number of residual rows.
        slices: Row slice of each model in the stacked residual.
        nv: Velocity dimension of the robot's model.
    """

    def __init__(self, model: pin.Model, constraint_models):
        self.models = tuple(constraint_models)
        kinds = []
        for i, cm in enumerate(self.models):
            kind = _KINDS.get(type(cm).__name__)
            if kind is None:
                raise ClosureSpecError(
                    f"closure {i}: constraint model {type(cm).__name__} is not supported "
                    "(PointAnchorConstraintModel or FrameAnchorConstraintModel)"
                )
            kinds.append(kind)
        self.kinds = tuple(kinds)
        offs = np.cumsum([0] + [cm.residualSize() for cm in self.models]).tolist()
        self.slices = tuple(slice(a, b) for a, b in zip(offs[:-1], offs[1:], strict=True))
        self.size = int(offs[-1])
        self.nv = model.nv
        self._six = tuple(i for i, k in enumerate(self.kinds) if k == "6d")
        self._pairs = tuple(zip(self.models, self.slices, strict=True))

    def __len__(self) -> int:
        return len(self.models)

    def new_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Fresh (residual, Jacobian) arrays of shapes (size,) and (size, nv)."""
        return np.zeros(self.size), np.zeros((self.size, self.nv))

    def residual(self, model: pin.Model, data: pin.Data, cdatas, q: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Stacked residual at q (every row of every closure), written into ``out``.

        Args:
            model: The robot's Pinocchio model.
            data: A work ``Data`` of that model.
            cdatas: The constraint datas (one per model).
            q: Configuration (nq,), Pinocchio order.
            out: Array (size,) to fill.

        Returns:
            ``out``.
        """
        pin.forwardKinematics(model, data, q)
        for (cm, sl), cd in zip(self._pairs, cdatas, strict=False):
            cm.calc(model, data, cd)
            out[sl] = cd.constraint_position_error
        return out

    def residual_jacobian(
        self, model: pin.Model, data: pin.Data, cdatas, q: np.ndarray, r: np.ndarray, J: np.ndarray, exact: bool = True
    ) -> None:
        """Stacked residual and constraint Jacobian at q, written into ``r`` and ``J``.

        Runs ``computeJointJacobians`` (which also places the joints) and each
        constraint's ``calc`` before its ``jacobian`` (a Jacobian taken without
        ``calc`` or ``computeJointJacobians`` is silently stale; ``cm.jacobian`` is
        ``pin.getConstraintJacobian`` without the dispatch). The caller guarantees ``model.nv > 0``
        (Pinocchio crashes on ``computeJointJacobians`` of a model without joints).

        Args:
            exact: True for d(residual)/dq everywhere (the '6d' rows corrected by
                ``Jlog6(c1Mc2) Ad(c2Mc1)``); False for Pinocchio's Jacobian, equal
                to it at closure (velocity-level uses).
        """
        pin.computeJointJacobians(model, data, q)
        for (cm, sl), cd in zip(self._pairs, cdatas, strict=False):
            cm.calc(model, data, cd)
            r[sl] = cd.constraint_position_error
            Jc = cm.jacobian(model, data, cd)  # = pin.getConstraintJacobian, bit for bit, cheaper
            J[sl] = Jc if Jc.ndim == 2 else Jc.reshape(-1, model.nv)  # eigenpy returns (rows,) when nv = 1
        if exact:
            for i in self._six:
                M = cdatas[i].c1Mc2
                sl = self.slices[i]
                J[sl] = (pin.Jlog6(M) @ M.inverse().action) @ J[sl]
