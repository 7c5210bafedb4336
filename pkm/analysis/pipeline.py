"""``analyze``: workspace, conditioning and singularities of any loaded closed-loop robot.

Generic: everything comes from the public core API (``robot.forward``,
``robot.jacobian``, ``robot.constraint_jacobian``, ``robot.frame_position``);
nothing here knows the paper's machine.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pkm.analysis.conditioning import Best, gci, kappa_of, refine_best, task_jacobians
from pkm.analysis.sampling import BOUNDARY, SOLVED, ActuatedGrid, Samples, actuated_grid, continuation
from pkm.analysis.singularities import DEFAULT_TOL, SampleClasses, classify_samples, loci, passive_distances
from pkm.analysis.workspace import TaskGrid, area_jacobian, boundary_mask, task_grid, task_points
from pkm.errors import PkmError

__all__ = ["ROWS", "Analysis", "analyze"]

#: Accepted ``rows`` (as ``robot.jacobian`` takes them).
ROWS = ("xy", "xyz", "full")


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`analyze` (arrays indexed by sample, C order over the grid).

    Attributes:
        robot: Robot name.
        frame, reference, rows: The task: velocity of ``frame`` relative to ``reference``.
        grid: The actuated grid.
        samples: Forward kinematics by continuation (q, status).
        J: (N, len(rows), n_actuated) task Jacobians (nan where not solved or parallel).
        kappa: (N,) condition numbers (inf singular, nan not solved).
        points: (N, d) task-frame positions in the reference frame, m (d = 2 for xy, else 3).
        classes: Singularity classification of the samples.
        loci: ``{"serial": (k, n_actuated), "parallel": ...}`` actuated-space crossing points.
        loci_points: The same loci in task coordinates (m), when J is square.
        boundary: (N,) solved samples next to a sample where continuation stopped.
        area_jacobian: Integral of |det J| over the solved cells (m^2), or None.
        area_error: Sampling error estimate of the areas (m^2): the area of the solved
            cells that have an unsolved neighbour (where the grid resolves the
            workspace boundary), or None.
        task_grid: Task-space cross-check of the area (None unless two rows).
        gci: Global conditioning index (mean of 1/kappa, weighted as ``gci_weighting``).
        gci_weighting: ``"task_area"`` (|det J| per cell, square J) or ``"actuated_volume"``.
        best: The refined best-conditioned configuration.
        best_sample: Index of the best sample the refinement started from.
        best_point: Task-frame position at the best configuration (m).
        tol: Singularity threshold on the distances used.
        seconds: Wall time by stage (s).
    """

    robot: str
    frame: str
    reference: str
    rows: str
    grid: ActuatedGrid
    samples: Samples
    J: np.ndarray
    kappa: np.ndarray
    points: np.ndarray
    classes: SampleClasses
    loci: dict
    loci_points: dict
    boundary: np.ndarray
    area_jacobian: float | None
    area_error: float | None
    task_grid: TaskGrid | None
    gci: float
    gci_weighting: str
    best: Best
    best_sample: int
    best_point: np.ndarray
    tol: float = DEFAULT_TOL
    seconds: dict = field(default_factory=dict)

    @property
    def workspace_area(self) -> float | None:
        """Reached area (m^2) for two rows: the |det J| integral when defined, else the task-grid area."""
        if self.rows != "xy":
            return None
        if self.area_jacobian is not None:
            return self.area_jacobian
        return self.task_grid.area if self.task_grid is not None else None


def _check_task(robot, frame, reference, rows):
    if rows not in ROWS:
        raise PkmError(f"rows must be one of {', '.join(ROWS)}, got {str(rows)[:40]!r}")
    for what, name in (("frame", frame), ("reference", reference)):
        if what == "reference" and name == "world":
            continue
        if not isinstance(name, str) or not robot.model.existFrame(name):
            names = sorted({f.name for f in robot.model.frames})
            listed = ", ".join(names[:30]) + (", ..." if len(names) > 30 else "")
            raise PkmError(f"unknown {what} {str(name)[:60]!r} in {robot.name}; frames: {listed}")


def analyze(
    robot,
    frame: str,
    reference: str = "world",
    rows: str = "xy",
    grid=50,
    seed=None,
    progress: bool = False,
    bounds=None,
    tol: float = DEFAULT_TOL,
    refine: bool = True,
) -> Analysis:
    """Workspace, conditioning and singularities of a closed-loop robot on an actuated grid.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`, or a URDF/MJCF path (loaded
            with :func:`pkm.core.loader.load`; for bundled names use ``pkm.load``).
        frame: Task frame (its velocity and position are analysed).
        reference: Frame the task is measured in, or ``"world"``.
        rows: ``"xy"`` (two rows: areas in m^2), ``"xyz"`` or ``"full"``.
        grid: Samples per actuated axis (int or one per axis).
        seed: Full configuration picking the assembly mode (default: the
            robot's default seed).
        progress: Draw a progress bar on stderr.
        bounds: ``{joint: (lo, hi)}`` sampling bounds (m or rad); required for
            joints with infinite limits.
        tol: Singularity threshold on the distances.
        refine: Refine the best configuration with scipy (else the best sample).

    Returns:
        :class:`Analysis`.

    Raises:
        PkmError: bad frame, reference, rows, grid or bounds (named);
        UnreachableError: no sample closes near the start.
    """
    from pkm.util.progress import Progress

    if isinstance(robot, (str,)) or hasattr(robot, "__fspath__"):
        from pkm.core.loader import load  # a URDF/MJCF path (bundled names: pkm.load, a layer above)

        robot = load(robot)
    _check_task(robot, frame, reference, rows)
    g = actuated_grid(robot, grid, bounds)
    bar = Progress(13, enabled=progress)
    marks = {"next": 1}

    def on_progress(done, total):
        while marks["next"] <= 10 and done >= marks["next"] * total / 10:
            bar.step(f"forward kinematics {done}/{total} samples")
            marks["next"] += 1

    t = {}
    t0 = time.perf_counter()
    S = continuation(robot, g, seed, progress=on_progress)
    t["continuation"] = time.perf_counter() - t0
    solved = S.solved

    t0 = time.perf_counter()
    jac = task_jacobians(robot, S.q, solved, frame, reference, rows)
    kappa = kappa_of(jac.J)
    kappa = np.where(jac.parallel, np.inf, kappa)
    pdist, prank = passive_distances(robot, S.q, solved, tol)
    classes = classify_samples(kappa, jac.parallel, pdist, prank, solved, tol)
    t["jacobians"] = time.perf_counter() - t0
    bar.step("Jacobians, kappa, singularities")

    ok = solved & np.isfinite(kappa)
    if not ok.any():
        raise PkmError(
            f"{robot.name}: the task Jacobian ({frame} in {reference}, rows {rows}) has lost rank "
            f"at every solved sample; choose other rows or frames"
        )
    t0 = time.perf_counter()
    P = task_points(robot, S.q, solved, frame, reference, rows)
    square = jac.J.shape[1] == jac.J.shape[2]
    A_jac = area_jacobian(jac.J, solved, g.cell_volume) if rows == "xy" else None
    tg = task_grid(P, jac.J, solved, g.steps, 2 * max(g.shape)) if rows == "xy" else None
    bnd = boundary_mask(S.status, g.shape, SOLVED, BOUNDARY)
    edge = boundary_mask(np.where(S.status == SOLVED, SOLVED, BOUNDARY), g.shape, SOLVED, BOUNDARY)
    lc = loci(jac.J, classes, g.shape, S.actuated)
    lp = (
        loci(jac.J, classes, g.shape, np.where(np.isfinite(P), P, 0.0))
        if square
        else {"serial": np.zeros((0, P.shape[1])), "parallel": np.zeros((0, P.shape[1]))}
    )
    if square:
        Jm = np.where(np.isfinite(jac.J), jac.J, 0.0)
        w = np.where(solved, np.abs(np.linalg.det(Jm)) * g.cell_volume, np.nan)
        weighting = "task_area"
    else:
        w = np.where(solved, g.cell_volume, np.nan)
        weighting = "actuated_volume"
    G = gci(kappa, w)
    # sampling error of the area: the area of the solved cells next to an unsolved sample
    A_err = float(np.nansum(w[edge])) if (rows == "xy" and square) else None
    t["workspace"] = time.perf_counter() - t0
    bar.step("workspace and GCI")

    t0 = time.perf_counter()
    kk = np.where(ok, kappa, np.inf)
    kb = int(np.argmin(kk))
    if refine:
        best = refine_best(robot, S.q[kb], g.lower, g.upper, frame, reference, rows)
    else:
        best = Best(S.actuated[kb].copy(), np.array(S.q[kb]), float(kappa[kb]), float(kappa[kb]), 0)
    t["refine"] = time.perf_counter() - t0
    bar.step("best-conditioned configuration")
    sel = {"xy": [0, 1]}.get(rows, [0, 1, 2])
    return Analysis(
        robot.name,
        frame,
        reference,
        rows,
        g,
        S,
        jac.J,
        kappa,
        P,
        classes,
        lc,
        lp,
        bnd,
        A_jac,
        A_err,
        tg,
        G,
        weighting,
        best,
        kb,
        robot.frame_position(best.q, frame, reference)[sel],
        tol,
        t,
    )
