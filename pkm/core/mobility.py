"""Mobility of a closed-loop mechanism at a closed configuration, idle motions, actuation.

With the constraint Jacobian J_c (every row, the base's columns left out) at a
*closed* configuration:

- **mobility** = (number of coordinates) - rank(J_c): never the row count ('6d'
  closures of planar loops have redundant rows; only the rank tells);
- the actuators are **independent** when the closed motions (null space of J_c) move
  them in every direction: rank(N_a) = n_a with N_a the actuated rows of a null-space
  basis. Otherwise the actuators listed after an independent set (in sidecar order)
  are *dependent* and the sidecar is refused (:class:`pkm.errors.ClosureSpecError`);
- the motions left with the actuators locked are the null space of J_c's passive
  columns. Those that move no frame origin and rotate no frame outside the loops
  are **idle motions** (a rod spinning about its own axis between two ball joints,
  two coaxial joints sharing one rotation): accepted with a
  :class:`pkm.errors.PkmWarning` naming the joints, and resolved by minimum-norm
  solutions (forward kinematics and Jacobian). Any other such motion is a degree of
  freedom no actuator drives, an **undriven motion** (an under-actuated robot: a biped
  whose ``name_mot`` lists only its loop motors): accepted with one PkmWarning naming
  the joints it moves, and resolved as the community's toolbox does: forward
  kinematics keeps it where the seed put it (least change, minimum norm), the
  closed-loop Jacobian is the minimum-norm one (:attr:`Mobility.undriven`).

Ranks use the relative singular-value threshold :data:`pkm.core.constraints.RANK_RTOL`.
At load the mechanism is closed at its home actuator values (midpoint of finite
limits, else 0) and two nearby values; the highest rank wins (a singular closed
configuration would overstate the mobility). A robot that cannot close there loads
with a PkmWarning giving the least residual found and the closures that stay open,
and the generic rank of sampled configurations, replaced at its first closure;
dependent actuators are refused only when measured at a closed configuration.
When dependent actuators come from a '6d' closure whose rotation rows over-constrain
the loop (a weld where the joint is a ball, say), the message names that closure.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pkm.core.constraints import RANK_RTOL
from pkm.errors import ClosureSpecError, PkmError, PkmWarning

__all__ = ["FRAME_TOL", "Mobility", "analyze", "analyze_robot", "check_actuation", "loop_joints"]

#: Largest frame velocity (m/s or rad/s per unit passive rate) of a motion that "moves no frame".
FRAME_TOL = 1e-7
#: Iterations of the closure attempts made at load.
_LOAD_ITER = 100
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class Mobility:
    """What :func:`analyze` found.

    Attributes:
        mobility: Degrees of freedom of the closed mechanism relative to its base
            (idle motions included).
        rank: Rank of the constraint Jacobian (base columns left out).
        idle: Number of idle motions.
        idle_joints: Passive joints that the idle motions move.
        dependent: Actuated joints that depend on the others (empty when fine).
        uncontrolled: Number of non-idle motions with the actuators locked.
        uncontrolled_joints: Passive joints those move.
        closed: True when measured at a closed configuration, False for the generic
            rank of sampled (not closed) configurations.
        passive_rank: Rank of the passive columns of the constraint Jacobian.
        overconstraining: '6d' closures whose rotation rows make the actuators dependent
            (as '3d' they would not be).
        residual: Least closure residual found (m, rad) when not closed, else 0.
        open_closures: Closures (names) that stay open at that least residual.
    """

    mobility: int
    rank: int
    idle: int = 0
    idle_joints: tuple[str, ...] = ()
    dependent: tuple[str, ...] = ()
    uncontrolled: int = 0
    uncontrolled_joints: tuple[str, ...] = ()
    closed: bool = True
    passive_rank: int = 0
    overconstraining: tuple[str, ...] = ()
    residual: float = 0.0
    open_closures: tuple[str, ...] = ()

    @property
    def undriven(self) -> tuple[str, ...]:
        """Joints moved by the motions no actuator drives (not idle): empty for a fully
        actuated robot."""
        return self.uncontrolled_joints


def _null_space(A: np.ndarray, tol_abs: float | None = None) -> tuple[np.ndarray, int]:
    """Orthonormal null-space basis (columns) of A and its rank (relative RANK_RTOL cut,
    or an absolute one)."""
    n = A.shape[1]
    if A.shape[0] == 0 or n == 0:
        return np.eye(n), 0
    # the full Vt (n x n) without a full U: for m >= n the thin SVD already has it (a 30000 x 30000
    # U of 10 000 '3d' closures would take 7 GiB)
    _, s, Vt = np.linalg.svd(A, full_matrices=A.shape[0] < n)
    cut = tol_abs if tol_abs is not None else RANK_RTOL * max(float(s[0]) if s.size else 0.0, 1e-300)
    rank = int(np.sum(s > cut))
    return Vt[rank:].T, rank


def loop_joints(robot) -> set[int]:
    """Ids of the joints on some loop: on the path from either closure side to their
    common ancestor."""
    m = robot.model
    out: set[int] = set()
    for cm in robot.constraint_models:
        a, b = set(m.supports[cm.joint1_id]), set(m.supports[cm.joint2_id])
        out |= (a ^ b) - {0}
    return out


def _joint_of_v(model: pin.Model) -> list[int]:
    owner = [0] * model.nv
    for j in range(1, model.njoints):
        jm = model.joints[j]
        for i in range(jm.idx_v, jm.idx_v + jm.nv):
            owner[i] = j
    return owner


def _names_of(robot, cols, basis: np.ndarray) -> tuple[str, ...]:
    """Joints (by name, model order) with a significant component in the basis rows."""
    if basis.size == 0:
        return ()
    owner = _joint_of_v(robot.model)
    weight = np.linalg.norm(basis, axis=1)
    ids = sorted({owner[cols[i]] for i in np.flatnonzero(weight > 1e-6)})
    return tuple(robot.model.names[j] for j in ids)


def analyze(robot, q: np.ndarray) -> Mobility:
    """Mobility, idle motions and actuation at a closed configuration q.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        q: A closed configuration (residual <= 1e-8, not checked here).

    Returns:
        A :class:`Mobility` (closed=True).
    """
    model = robot.model
    cols = np.setdiff1d(np.arange(model.nv), robot.base_idx_v)
    if not robot.constraint_models or model.nv == 0:
        return Mobility(int(cols.size), 0)
    J = robot.constraint_jacobian(q)
    N, rank = _null_space(J[:, cols])
    mobility = int(cols.size - rank)
    pos = {int(c): i for i, c in enumerate(cols)}
    act_rows = [pos[int(i)] for i in robot.actuated_idx_v]
    # independent actuators: greedy in sidecar order on the actuated rows of the null space
    dependent = []
    kept: list[int] = []
    Na = N[act_rows] if N.size else np.zeros((len(act_rows), 0))
    for k in range(len(act_rows)):
        trial = Na[kept + [k]] if Na.shape[1] else np.zeros((len(kept) + 1, 0))
        r = int(np.sum(np.linalg.svd(trial, compute_uv=False) > 1e-9)) if trial.size else 0
        if r == len(kept) + 1:
            kept.append(k)
        else:
            dependent.append(robot.actuated[k])
    over = _overconstraining(robot, J, cols, act_rows) if dependent else ()
    pas = robot.passive_idx_v
    Np, prank = _null_space(J[:, pas]) if pas.size else (np.zeros((0, 0)), 0)
    idle, unc = 0, 0
    idle_names: tuple[str, ...] = ()
    unc_names: tuple[str, ...] = ()
    if Np.shape[1]:
        data = model.createData()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        inside = loop_joints(robot)
        rows = []
        for fid in range(1, len(model.frames)):
            Jf = pin.getFrameJacobian(model, data, fid, _LWA)
            rows.append(Jf[:3])
            if model.frames[fid].parentJoint not in inside:
                rows.append(Jf[3:])
        G = np.vstack(rows)[:, pas]
        GN = G @ Np
        scale = max(1.0, float(np.abs(G).max()))
        K, grank = _null_space(GN, tol_abs=FRAME_TOL * scale)
        idle = int(Np.shape[1] - grank)
        pcols = pas.tolist()
        idle_names = _names_of(robot, pcols, Np @ K) if idle else ()
        unc = int(grank)
        if unc:
            # the complement of the idle motions inside the passive null space
            _, _, Vt = np.linalg.svd(GN, full_matrices=True)
            unc_names = _names_of(robot, pcols, Np @ Vt[:grank].T)
    return Mobility(
        mobility, int(rank), idle, idle_names, tuple(dependent), unc, unc_names, True, int(prank), tuple(over)
    )


def _dependent_count(J: np.ndarray, cols, act_rows) -> int:
    """Number of dependent actuators with the constraint Jacobian J."""
    N, _ = _null_space(J[:, cols])
    Na = N[act_rows] if N.size else np.zeros((len(act_rows), 0))
    r = int(np.sum(np.linalg.svd(Na, compute_uv=False) > 1e-9)) if Na.size else 0
    return len(act_rows) - r


def _overconstraining(robot, J: np.ndarray, cols, act_rows) -> tuple[str, ...]:
    """The '6d' closures whose rotation rows alone make actuators dependent."""
    out: list[str] = []
    base = _dependent_count(J, cols, act_rows)
    for cm, kind, sl in zip(robot.constraints.models, robot.constraints.kinds, robot.constraints.slices, strict=True):
        if kind != "6d":
            continue
        keep = np.ones(J.shape[0], dtype=bool)
        keep[sl.start + 3 : sl.stop] = False
        if _dependent_count(J[keep], cols, act_rows) < base:
            out.append(cm.name or f"closure {len(out)}")
    return tuple(out)


def check_actuation(robot, info: Mobility) -> None:
    """Refuse dependent actuators; warn about undriven and idle motions.

    Raises:
        ClosureSpecError: names the dependent actuators (and the '6d' closures that
            over-constrain the loop, when that is the cause).
    """
    n = len(robot.actuated)
    head = (
        f"{robot.source}: name_mot lists {n} actuated joint(s) but the closed-loop mechanism has "
        f"{info.mobility} degree(s) of freedom ({info.idle} idle)"
    )
    if info.dependent:
        why = ""
        if info.overconstraining:
            why = (
                f"; closure(s) {', '.join(info.overconstraining)} of type '6d' over-constrain the loop (their "
                "rotation rows lock motions the joints allow, a weld where the loop closes on a ball or revolute "
                "joint): as '3d' point closures the actuators would be independent"
            )
        raise ClosureSpecError(
            f"{head}: actuated joint(s) {', '.join(info.dependent)} cannot move independently of the others{why}"
        )
    if info.uncontrolled:
        shown = ", ".join(info.uncontrolled_joints[:12]) + (" ..." if len(info.uncontrolled_joints) > 12 else "")
        warnings.warn(
            f"{head}: {info.uncontrolled} motion(s) of joint(s) {shown} are not driven by any actuator; "
            "under-actuated: forward kinematics keeps them at the seed's values (least change, minimum norm) and "
            "the Jacobian is the minimum-norm one (robot.mobility_info.undriven; actuated= drives them, free= "
            "acknowledges them)",
            PkmWarning,
            stacklevel=5,
        )
    if info.idle:
        shown = ", ".join(info.idle_joints[:12]) + (" ..." if len(info.idle_joints) > 12 else "")
        warnings.warn(
            f"{robot.source}: {info.idle} idle motion(s) of joint(s) {shown} (they move no frame origin and no "
            "frame outside the loops); resolved by minimum-norm solutions",
            PkmWarning,
            stacklevel=5,
        )


def _home(robot) -> np.ndarray:
    """Home actuator values: midpoint of finite limits, else 0 clipped into the limits."""
    lo, hi = robot.lower, robot.upper
    finite = np.isfinite(lo) & np.isfinite(hi)
    return np.where(finite, 0.5 * (np.where(finite, lo, 0.0) + np.where(finite, hi, 0.0)), np.clip(0.0, lo, hi))


def _home_seed(robot, home: np.ndarray) -> np.ndarray:
    q = pin.neutral(robot.model)
    q[robot.actuated_idx_q] = home
    return q


def _close_freely(robot, q: np.ndarray | None, max_iter: int = 200) -> np.ndarray | None:
    """A closed configuration (residual <= 1e-10) found by damped least squares on every
    coordinate but the base's (actuators included), from q (None: a sampled one); None
    when the loops do not close from there."""
    model = robot.model
    q = robot._sample_configurations(1)[0] if q is None else q.copy()
    cols = np.setdiff1d(np.arange(model.nv), robot.base_idx_v)
    r = robot.constraint_residual(q)
    f = float(r @ r)
    lam = 1e-6
    for _ in range(max_iter):
        if f <= 1e-20:
            return q
        J = robot.constraint_jacobian(q)[:, cols]
        G = J.T @ J
        G[np.diag_indices_from(G)] += lam * max(1.0, float(np.trace(G)) / max(1, cols.size))
        v = np.zeros(model.nv)
        v[cols] = np.clip(-np.linalg.solve(G, J.T @ r), -0.5, 0.5)
        trial = pin.integrate(model, q, v)
        rt = robot.constraint_residual(trial)
        ft = float(rt @ rt)
        if ft < f:
            q, r, f, lam = trial, rt, ft, max(lam / 3.0, 1e-12)
        else:
            lam *= 4.0
            if lam > 1e12:
                break
    return q if f <= 1e-20 else None


def _closures(robot) -> list[np.ndarray]:
    """Up to three closed configurations near home (empty when none closes)."""
    from pkm.core.forward import solve_closure

    home = _home(robot)
    q0 = None
    for seed in (None, "neutral"):
        try:
            s = None
            if seed == "neutral":
                s = pin.neutral(robot.model)
                s[robot.actuated_idx_q] = home
            q0 = solve_closure(robot, home, seed=s, max_iter=_LOAD_ITER, _analyze=False)
            break
        except PkmError:
            continue
    if q0 is None:
        # the actuators released too: a closed configuration anywhere, to measure at
        for start in (_home_seed(robot, home), None):
            q0 = _close_freely(robot, start)
            if q0 is not None:
                return [q0]
        return []
    out = [q0]
    span = np.where(np.isfinite(robot.upper - robot.lower), 0.05 * (robot.upper - robot.lower), 0.05)
    for sign in (1.0, -1.0):
        a = np.clip(
            home + sign * span * np.array([1.0 if i % 2 == 0 else -1.0 for i in range(home.size)]),
            robot.lower,
            robot.upper,
        )
        try:
            out.append(solve_closure(robot, a, seed=q0, max_iter=_LOAD_ITER, _analyze=False))
        except PkmError:
            pass
    return out


def analyze_robot(robot) -> Mobility:
    """The mobility at load: at the best of a few closed configurations near home, else
    the generic rank of sampled configurations; checked by :func:`check_actuation`.

    Raises:
        ClosureSpecError: dependent actuators or uncontrolled motions.
    """
    cols = robot.model.nv - robot.base_idx_v.size
    if not robot.constraint_models or robot.model.nv == 0:
        return Mobility(int(cols), 0)
    found = [analyze(robot, q) for q in _closures(robot)]
    if not found:
        # generic configurations: the rank (dependent actuators and idle motions need a closure)
        residual, open_ = _least_residual(robot)
        info = Mobility(
            int(cols - robot._generic_rank),
            int(robot._generic_rank),
            closed=False,
            residual=residual,
            open_closures=open_,
        )
        shown = ", ".join(open_[:8]) + (" ..." if len(open_) > 8 else "")
        warnings.warn(
            f"{robot.source}: the loops do not close (at the home actuator values, nor with the actuators "
            f"released): least closure residual found "
            f"{residual:.3g} (m, rad), closure(s) {shown or '?'} stay open; loaded, but forward kinematics raises "
            "UnreachableError where the loops cannot close",
            PkmWarning,
            stacklevel=4,
        )
        return info
    info = max(found, key=lambda m: (m.rank, m.passive_rank))
    check_actuation(robot, info)
    return info


def _least_residual(robot) -> tuple[float, tuple[str, ...]]:
    """The least closure residual norm found from the home seeds (m, rad) and the
    closures open there (residual above the forward solver's acceptance)."""
    from pkm.core.forward import ACCEPT_TOL, _attempt

    home = _home(robot)
    best, best_q = np.inf, None
    for seed in (robot.default_seed, None):
        try:
            if seed is not None:
                q = seed(home)
            else:
                q = pin.neutral(robot.model)
            q[robot.actuated_idx_q] = home
            qs, f2 = _attempt(robot, q, ACCEPT_TOL**2, _LOAD_ITER, robot.buffers())
        except PkmError:
            continue
        if f2 < best:
            best, best_q = f2, qs
    if best_q is None:
        return float("nan"), ()
    r = robot.constraint_residual(best_q)
    names = tuple(
        cm.name or f"closure {i}"
        for i, (cm, sl) in enumerate(zip(robot.constraints.models, robot.constraints.slices, strict=True))
        if float(np.linalg.norm(r[sl])) > 1e-8
    )
    return float(np.sqrt(best)), names
