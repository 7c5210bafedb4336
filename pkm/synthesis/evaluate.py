"""One design evaluated: its objectives, its constraint margins, or why it failed.

:func:`evaluate_design` never raises on a bad design: a builder that raises, loops
that do not close, a region point not reached, a singularity in the region or
kappa above the bound make a record with ``status`` ``"failed"`` (the design could
not be evaluated) or ``"infeasible"`` (evaluated, a requirement not met) and the
reason; the optimisers see its penalised score. It is a module-level function of
picklable arguments (the :class:`Problem` and the parameter vector), so Dask sends
those and builds the robot on the worker.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from pkm.core.task import Task
from pkm.errors import JointLimitError, PkmError, SingularityError, UnreachableError
from pkm.synthesis.objectives import NEEDS_ANALYSIS, NEEDS_REGION, SENSE, check_objectives, link_lengths, size_expr
from pkm.synthesis.parametric import Parameter
from pkm.synthesis.region import Region
from pkm.util.text import brief

__all__ = ["MODES", "PENALTY", "Problem", "evaluate_design", "score"]

#: Score of a failed design (an infeasible one: PENALTY * (1 + its violation)).
PENALTY = 1e6
MODES = ("home", "any")
#: kappa above which a region point counts as singular
SINGULAR_KAPPA = 1e8
#: configurations tried besides home with ``modes="any"``
ANY_SEEDS = 8
#: samples per actuated joint of the workspace analysis by default
DEFAULT_GRID = 15


@dataclass(frozen=True)
class Problem:
    """What a synthesis asks (everything an evaluation needs; picklable).

    Attributes:
        builder: A parametric robot (:mod:`pkm.synthesis.parametric`).
        parameters: The searched parameters, in order.
        task: The task (frame, reference, rows) of every Jacobian.
        objectives: Objective names (:mod:`pkm.synthesis.objectives`).
        region: The task region, or None.
        max_kappa: Largest kappa allowed over the region, or None.
        modes: ``"home"`` (the home's assembly and working mode) or ``"any"``.
        grid: Samples per actuated joint of the workspace analysis.
        bounds: ``{joint: (lo, hi)}`` sampling bounds of the analysis (m or rad).
        fixed: Values of other builder parameters (m or rad), else their defaults.
        size_expr: An expression of the parameters for the ``size`` objective, or None.
    """

    builder: object
    parameters: tuple[Parameter, ...]
    task: Task
    objectives: tuple[str, ...] = ("isotropy",)
    region: Region | None = None
    max_kappa: float | None = None
    modes: str = "home"
    grid: int = DEFAULT_GRID
    bounds: Mapping | None = None
    fixed: Mapping[str, float] = field(default_factory=dict)
    size_expr: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "objectives", check_objectives(self.objectives))
        if not self.parameters:
            raise PkmError("a synthesis needs at least one --param NAME LO HI")
        names = [p.name for p in self.parameters]
        if len(set(names)) != len(names):
            raise PkmError(f"a parameter is given twice: {', '.join(names)}")
        known = self.builder.defaults()  # type: ignore[attr-defined]
        unknown = [n for n in [*names, *self.fixed] if n not in known]
        if unknown:
            raise PkmError(f"unknown parameter(s) {', '.join(unknown)}; the robot has {', '.join(known) or 'none'}")
        if self.modes not in MODES:
            raise PkmError(f"modes must be one of {', '.join(MODES)}, got {brief(self.modes)}")
        needs = NEEDS_REGION & set(self.objectives)
        if (needs or self.max_kappa is not None) and self.region is None:
            raise PkmError(f"{', '.join(sorted(needs)) or '--max-kappa'} needs a task region (--region)")
        if self.max_kappa is not None and not (math.isfinite(self.max_kappa) and self.max_kappa >= 1):
            raise PkmError(f"--max-kappa must be a finite number >= 1, got {self.max_kappa:g}")
        if isinstance(self.grid, bool) or not isinstance(self.grid, int) or self.grid < 2:
            raise PkmError(f"the analysis grid must be an integer >= 2 samples per joint, got {brief(self.grid)}")

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def lower(self) -> np.ndarray:
        return np.array([p.lo for p in self.parameters])

    @property
    def upper(self) -> np.ndarray:
        return np.array([p.hi for p in self.parameters])

    def values(self, x) -> dict[str, float]:
        """``{name: value}`` of a parameter vector (with the fixed values and the builder's defaults)."""
        searched = {p.name: float(v) for p, v in zip(self.parameters, x, strict=True)}
        return {**self.builder.defaults(), **dict(self.fixed), **searched}  # type: ignore[attr-defined]


def score(problem: Problem, record: dict) -> list[float]:
    """What the optimisers minimise for a record: ``sign * value`` per objective, or the penalty."""
    if record["status"] == "ok":
        return [SENSE[k] * float(record["objectives"][k]) for k in problem.objectives]
    v = float(record.get("violation") or 0.0) if record["status"] == "infeasible" else 1.0
    return [PENALTY * (1.0 + min(v, 1e3))] * len(problem.objectives)


def _analysis(robot, problem: Problem):
    from pkm.analysis.pipeline import analyze

    t = problem.task
    return analyze(
        robot,
        t.frame,
        reference=t.reference,
        rows=t.rows,
        grid=problem.grid,
        bounds=dict(problem.bounds) if problem.bounds else None,
        refine=True,
    )


def _workspace(a, robot) -> float:
    from pkm.analysis.report import analysis_document

    doc = analysis_document(a, robot)
    key = "workspace_area_m2" if a.rows == "xy" else "workspace_volume_m3"
    v = doc.get(key)
    if v is None:
        raise PkmError(f"the analysis gives no {key} for rows {a.rows}")
    return float(v)


def _kappa(robot, q, task: Task) -> float:
    from pkm.analysis.conditioning import kappa_of

    J = robot.jacobian(q, frame=task.frame, reference=task.reference, rows=task.rows)
    return float(kappa_of(task.scale(J)))


def _signature(robot, q, task: Task) -> tuple[int, ...]:
    """Signs of det of the square passive constraint block and of the square task Jacobian: both change
    only through a singularity, so points joined without one share them (one assembly / working mode)."""
    out = []
    J = robot.constraint_jacobian(q)[robot.constraint_rows][:, robot.passive_idx_v]
    if J.size and J.shape[0] == J.shape[1]:
        out.append(int(np.sign(np.linalg.det(J))))
    Jt = robot.jacobian(q, frame=task.frame, reference=task.reference, rows=task.rows)
    if Jt.shape[0] == Jt.shape[1]:
        out.append(int(np.sign(np.linalg.det(Jt))))
    return tuple(out)


def _home(robot):
    """The robot's home configuration (``robot.home``), or None."""
    try:
        h = getattr(robot, "home", None)
        if callable(h):
            h = h()
    except PkmError:
        return None
    return None if h is None else np.asarray(h, float)


def _seeds(robot, problem: Problem) -> list[np.ndarray | None]:
    """Home, and with ``modes="any"`` closed configurations of other modes: forward kinematics at
    actuated values drawn within the limits from random passive seeds (a fixed random stream: the
    same seeds for every run), at most :data:`ANY_SEEDS` of them."""
    home = _home(robot)
    seeds: list[np.ndarray | None] = [home]
    if problem.modes != "any":
        return seeds
    import pinocchio as pin

    rng = np.random.default_rng(20111)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    for _ in range(4 * ANY_SEEDS):
        if len(seeds) > ANY_SEEDS:
            break
        q0 = pin.neutral(robot.model)
        if robot.euclidean:
            q0 = rng.uniform(-np.pi, np.pi, robot.model.nq)
        try:
            seeds.append(robot.forward(rng.uniform(lo, hi), seed=q0))
        except PkmError:
            continue
    return seeds


def _reach(robot, problem: Problem, seed) -> dict:
    """IK over the region from ``seed`` by continuation (each point seeded by its nearest solved neighbour)."""
    task = problem.task
    inverse = getattr(robot, "inverse", None)
    if inverse is None:
        raise PkmError("region checks need closed-loop inverse kinematics (robot.inverse), missing in this pkm")
    region = problem.region
    assert region is not None
    d = len(task.linear)
    P = region.for_dim(d)
    start = 0
    if seed is not None:
        p0 = robot.frame_position(seed, task.frame, task.reference)[:d]
        start = int(np.argmin(np.linalg.norm(P - p0, axis=1)))
    order = [start]
    left = set(range(len(P))) - {start}
    dist = np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2) if len(P) <= 3000 else None
    Q = np.full((len(P), robot.model.nq), np.nan)
    kap = np.full(len(P), np.nan)
    reason = None
    done: list[int] = []
    while order:
        i = order.pop(0)
        if done:
            di = dist[i, done] if dist is not None else np.linalg.norm(P[done] - P[i], axis=1)
            s = Q[done[int(np.argmin(di))]]
        else:
            s = seed
        try:
            q = inverse(P[i], frame=task.frame, reference=task.reference, rows=task.rows, seed=s)
            robot.check_actuated(robot.actuated_values(q))
            k = _kappa(robot, q, task)
        except (UnreachableError, JointLimitError) as exc:
            reason = f"region point {np.round(P[i], 6).tolist()} m not reached: {brief(str(exc), 200)}"
            break
        except SingularityError as exc:
            reason = f"singular at region point {np.round(P[i], 6).tolist()} m: {brief(str(exc), 200)}"
            break
        if not k < SINGULAR_KAPPA:
            reason = f"singular at region point {np.round(P[i], 6).tolist()} m (kappa {k:.3g})"
            break
        Q[i], kap[i] = q, k
        done.append(i)
        if not order and left:  # next: the unsolved point nearest to any solved one
            rest = np.array(sorted(left))
            dd = np.linalg.norm(P[rest][:, None, :] - P[done][None, :, :], axis=2).min(axis=1)
            nxt = int(rest[int(np.argmin(dd))])
            left.discard(nxt)
            order.append(nxt)
    reached = int(np.sum(np.isfinite(kap)))
    out = {"Q": Q, "kappa": kap, "reached": reached, "total": len(P), "reason": reason, "points": P}
    if reason is None:
        sigs = {_signature(robot, Q[i], task) for i in range(len(P))}
        if len(sigs) > 1:
            out["reason"] = f"the region spans {len(sigs)} assembly/working modes (determinant signs {sorted(sigs)})"
        out["mode"] = next(iter(sigs)) if sigs else ()
    return out


def _refine_worst(robot, problem: Problem, R: dict) -> tuple[float, list[float]]:
    """Local maximisation of kappa around the worst region point (within the box or disk)."""
    from scipy.optimize import minimize

    region = problem.region
    assert region is not None
    task = problem.task
    k, P, Q = R["kappa"], R["points"], R["Q"]
    w = int(np.nanargmax(k))
    best = [float(k[w]), P[w].tolist()]
    if region.kind not in ("box", "disk"):
        return best[0], best[1]
    d = P.shape[1]
    v = np.array(region.values)

    def inside(p):
        if region.kind == "box":
            lo, hi = v[: len(v) // 2], v[len(v) // 2 :]
            m = len(lo)
            return np.concatenate([np.clip(p[:m], lo, hi), p[m:]])
        c = v[:2]
        r = np.linalg.norm(p[:2] - c)
        out = p.copy()
        if r > v[2]:
            out[:2] = c + (p[:2] - c) * v[2] / r
        return out

    state = {"q": Q[w]}

    def f(p):
        p = inside(np.asarray(p, float))
        try:
            q = robot.inverse(p, frame=task.frame, reference=task.reference, rows=task.rows, seed=state["q"])
            robot.check_actuated(robot.actuated_values(q))
            kk = _kappa(robot, q, task)
        except (PkmError, np.linalg.LinAlgError):
            return 0.0
        if kk > best[0]:
            best[0], best[1] = kk, p.tolist()
            state["q"] = q
        return -kk

    h = region.resolution or 0.01
    simplex = [P[w]] + [P[w] + h * np.eye(d)[i] for i in range(d)]
    minimize(f, P[w], method="Nelder-Mead", options={"initial_simplex": np.array(simplex), "maxfev": 20 * d})
    return best[0], best[1]


def _region_objectives(robot, problem: Problem, rec: dict) -> dict | None:
    """Reach the region (in the best mode with ``any``); None when a requirement fails (rec says why)."""
    tried = []
    for seed in _seeds(robot, problem):
        R = _reach(robot, problem, seed)
        if R["reason"] is None:
            tried.append(R)
            if problem.modes == "home":
                break
        elif problem.modes == "home":
            rec["reason"] = R["reason"]
            rec["violation"] = 1.0 - R["reached"] / R["total"]
            rec["region_reached"] = R["reached"]
            return None
    if not tried:
        rec["reason"] = "no mode reaches the whole region"
        rec["violation"] = 1.0
        return None
    for R in tried:
        R["kappa_max"], R["worst_point"] = _refine_worst(robot, problem, R)
    R = min(tried, key=lambda r: r["kappa_max"])
    rec["mode"] = list(R["mode"])
    rec["region_reached"] = R["reached"]
    return R


def evaluate_design(problem: Problem, x) -> dict:
    """Evaluate one design (never raises on a bad design; see the module docstring).

    Returns:
        ``{"params", "status", "reason", "objectives", "margins", "violation",
        "mode", "region_reached", "seconds"}``; objectives and margins hold None
        where not computed.
    """
    t0 = time.perf_counter()
    values = problem.values(x)
    rec: dict = {
        "params": {n: values[n] for n in problem.names},
        "status": "failed",
        "reason": None,
        "objectives": dict.fromkeys(problem.objectives),
        "margins": {},
        "violation": None,
        "mode": None,
        "region_reached": None,
    }
    try:
        robot = problem.builder.build(values)  # type: ignore[attr-defined]
        obj = rec["objectives"]
        R = None
        if problem.region is not None:
            R = _region_objectives(robot, problem, rec)
            if R is None:
                rec["status"] = "infeasible"
                return rec
            kmax = R["kappa_max"]
            rec["margins"]["kappa_max"] = kmax
            rec["margins"]["worst_point"] = R["worst_point"]
            if problem.max_kappa is not None:
                rec["margins"]["max_kappa"] = problem.max_kappa - kmax
                if kmax > problem.max_kappa:
                    rec["status"] = "infeasible"
                    rec["reason"] = f"kappa {kmax:.6g} over the region exceeds --max-kappa {problem.max_kappa:g}"
                    rec["violation"] = (kmax - problem.max_kappa) / problem.max_kappa
                    return rec
            if "kappa_max" in obj:
                obj["kappa_max"] = kmax
        a = None
        if NEEDS_ANALYSIS & set(obj) or ("gci" in obj and R is None):
            a = _analysis(robot, problem)
        if "isotropy" in obj:
            assert a is not None
            obj["isotropy"] = float(a.best.kappa)
            rec["margins"]["isotropy_actuated"] = [float(v) for v in a.best.actuated]
        if "gci" in obj:
            if R is not None:
                obj["gci"] = float(np.mean(1.0 / R["kappa"]))
            else:
                assert a is not None
                obj["gci"] = float(a.gci)
        if "workspace" in obj:
            obj["workspace"] = _workspace(a, robot)
        if "size" in obj:
            obj["size"] = size_expr(problem.size_expr, values) if problem.size_expr else link_lengths(robot)
        bad = [k for k, v in obj.items() if v is None or not math.isfinite(v)]
        if bad:
            rec["reason"] = f"objective(s) {', '.join(bad)} not finite"
            return rec
        rec["status"] = "ok"
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as exc:  # noqa: BLE001 - a design that raises is a failed evaluation, never a stop
        rec["status"] = "failed"
        rec["reason"] = f"{type(exc).__name__}: {brief(str(exc), 300)}"
    finally:
        rec["seconds"] = round(time.perf_counter() - t0, 6)
    return rec
