"""``analyze``: workspace, conditioning and singularities of any loaded closed-loop robot.

Generic: everything comes from the public core API (``robot.forward``,
``robot.jacobian``, ``robot.constraint_jacobian``, ``robot.frame_position``);
nothing here knows the paper's machine. Task rows follow :mod:`pkm.core.task`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from pkm.analysis.conditioning import Best, gci, kappa_of, refine_best, task_jacobians
from pkm.analysis.reach import Reach
from pkm.analysis.sampling import (
    BOUNDARY,
    DEFAULT_MAX_JUMP,
    SOLVED,
    ActuatedGrid,
    Samples,
    actuated_grid,
    continuation,
)
from pkm.analysis.singularities import (
    DEFAULT_TOL,
    SampleClasses,
    classify_samples,
    locus_pairs,
    locus_points,
    passive_distances,
)
from pkm.analysis.workspace import Occupancy, _band, area_jacobian, boundary_mask, occupancy, task_points
from pkm.core.task import Task, axis_indices
from pkm.errors import JointLimitError, PkmError, SingularityError, UnreachableError
from pkm.util.text import brief

__all__ = ["Analysis", "Piece", "analyze"]

#: Largest number of restarts from the seed (other connected pieces of the workspace).
MAX_RESTARTS = 64


@dataclass(frozen=True)
class Piece:
    """One connected piece of the solved samples.

    Attributes:
        label: 1, 2, ... (``Analysis.piece_of`` holds each sample's label).
        samples: Number of solved samples.
        measure: Its workspace measure (m^2 or m^3), or None.
        error: Error estimate of the measure, or None.
        kappa_min: Smallest kappa over its samples (inf when all singular).
        best_sample: The sample of that kappa.
    """

    label: int
    samples: int
    measure: float | None
    error: float | None
    kappa_min: float
    best_sample: int


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`analyze` (arrays indexed by sample, C order over the grid).

    Attributes:
        robot: Robot name.
        task: The task (frame, reference, rows, characteristic length).
        grid: The actuated grid.
        samples: Forward kinematics by continuation (q, status).
        J: (N, len(rows), n_actuated) task Jacobians, angular rows scaled by the
            task's length (nan where not solved or parallel).
        kappa: (N,) condition numbers (inf singular, nan not solved).
        points: (N, d) task-frame positions in the reference frame on the task's
            translational rows (m; ``coords`` names them).
        coords: Names of the point coordinates (``("x", "y")``, ...).
        classes: Singularity classification of the samples.
        loci: ``{"serial": (k, n_actuated), "parallel": ...}`` actuated-space loci.
        locus_pairs: ``{"serial": (pairs, t), ...}``: the samples each locus lies between
            and the fraction of the way (:func:`pkm.analysis.singularities.locus_pairs`).
        loci_points: The same loci in task coordinates (m).
        boundary: (N,) solved samples next to a sample where continuation stopped.
        area_jacobian: Integral of |det J| over the solved cells (m^2; two actuators,
            rows x, y), a cross-check, or None.
        occupancy: The task-space occupancy of the whole workspace (the union of the
            pieces), or None when the task has no measure.
        pieces: The connected pieces of the solved samples.
        piece_of: (N,) piece label of each sample (0: not solved).
        gci: Global conditioning index (mean of 1/kappa, weighted as ``gci_weighting``).
        gci_weighting: ``"task_measure"`` (|det J| per cell, square J) or ``"actuated_volume"``.
        best: The refined best-conditioned configuration.
        best_sample: Index of the best sample the refinement started from.
        best_point: Task-frame position at the best configuration (m, ``coords``).
        search: One line saying how the workspace was found.
        tol: Singularity threshold on the distances used.
        seconds: Wall time by stage (s).
    """

    robot: str
    task: Task
    grid: ActuatedGrid
    samples: Samples
    J: np.ndarray
    kappa: np.ndarray
    points: np.ndarray
    coords: tuple[str, ...]
    classes: SampleClasses
    loci: dict
    locus_pairs: dict
    loci_points: dict
    boundary: np.ndarray
    area_jacobian: float | None
    occupancy: Occupancy | None
    pieces: tuple[Piece, ...]
    piece_of: np.ndarray
    gci: float
    gci_weighting: str
    best: Best
    best_sample: int
    best_point: np.ndarray
    search: str
    tol: float = DEFAULT_TOL
    seconds: dict = field(default_factory=dict)

    @property
    def frame(self) -> str:
        """The task frame."""
        return self.task.frame

    @property
    def reference(self) -> str:
        """The frame the task is measured in."""
        return self.task.reference

    @property
    def rows(self) -> str:
        """The task rows, canonically spelt (``"xy"``, ``"x,y,rz"``, ...)."""
        return self.task.rows

    @property
    def length(self) -> float | None:
        """The characteristic length (m) scaling the angular rows, or None."""
        return self.task.length

    @property
    def measure(self) -> float | None:
        """Measure of the reached task points: m^2 for two translational rows, m^3 for three."""
        return self.occupancy.measure if self.occupancy is not None else None

    @property
    def measure_error(self) -> float | None:
        """Error estimate of :attr:`measure` (same unit)."""
        return self.occupancy.error if self.occupancy is not None else None

    @property
    def workspace_area(self) -> float | None:
        """Reached area (m^2) for two translational rows, else None."""
        return self.measure if len(self.coords) == 2 else None

    @property
    def area_error(self) -> float | None:
        """Error estimate of :attr:`workspace_area` (m^2)."""
        return self.measure_error if len(self.coords) == 2 else None

    @property
    def workspace_volume(self) -> float | None:
        """Reached volume (m^3) for three translational rows, else None."""
        return self.measure if len(self.coords) == 3 else None

    @property
    def volume_error(self) -> float | None:
        """Error estimate of :attr:`workspace_volume` (m^3)."""
        return self.measure_error if len(self.coords) == 3 else None


def _check_task(robot, frame, reference, rows, length) -> Task:
    if frame is None:  # the robot's own task, each part given replacing its own
        d = robot.task
        frame, reference, rows = (
            d.frame,
            d.reference if reference is None else reference,
            d.axes if rows is None else rows,
        )
    else:  # a frame of the caller's: in world, rows xy, unless given
        reference = "world" if reference is None else reference
        rows = "xy" if rows is None else rows
    for what, name in (("frame", frame), ("reference", reference)):
        if what == "reference" and name == "world":
            continue
        if not isinstance(name, str) or not robot.model.existFrame(name):
            names = sorted({f.name for f in robot.model.frames})
            listed = ", ".join(names[:30]) + (", ..." if len(names) > 30 else "")
            raise PkmError(f"unknown {what} {str(name)[:60]!r} in {robot.name}; frames: {listed}")
    task = Task(frame, reference, rows, length)
    from pkm.core.home import still_message

    still = still_message(robot, task.frame, task.reference)
    if still is not None:
        raise PkmError(still + "; analyse a frame that moves (frame=, --frame)")
    return task


def _check_tol(tol) -> float:
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.integer, np.floating)):
        raise PkmError(f"tol must be a number in (0, 1) (a ratio of singular values), got {brief(tol)}")
    t = float(tol)
    if not (math.isfinite(t) and 0 < t < 1):
        raise PkmError(f"tol must be a number in (0, 1) (a ratio of singular values), got {brief(tol)}")
    return t


def _check_robot(robot):
    if isinstance(robot, str) or hasattr(robot, "__fspath__"):
        from pkm.core.loader import load  # a URDF/MJCF path (bundled names: pkm.load, a layer above)

        return load(robot)
    from pkm.core.robot import ClosedLoopRobot

    if not isinstance(robot, ClosedLoopRobot):
        raise PkmError(
            f"robot must be a loaded robot (pkm.load(...)) or a URDF/MJCF path, got {brief(robot)} "
            f"({type(robot).__name__})"
        )
    return robot


def _pieces(solved: np.ndarray, shape) -> np.ndarray:
    """Connected pieces of the solved samples (axis neighbours), labels 1.. (0: not solved)."""
    from scipy import ndimage

    lab, _ = ndimage.label(solved.reshape(shape))
    return lab.ravel().astype(np.int64)


def _search_line(S: Samples, n_pieces: int) -> str:
    info = S.search or {}
    sg = " x ".join(map(str, info.get("subgrid", [])))
    if info.get("coarse", 0):
        line = (
            f"no sample near the grid centre closed from the seed ({info['near']} tried); the first of "
            f"{info['coarse']} samples tried on a coarse {sg} sub-grid of the whole grid started the fill"
        )
    else:
        line = f"the fill started near the {'seed' if info.get('seeded') else 'grid centre'}"
    tries = info.get("restart_tries", 0)
    if tries:
        line += f"; {tries} unreached samples of the {sg} sub-grid retried from the seed, {S.restarts} closed"
    if info.get("crossings"):
        line += f"; {info['crossings']} steps across a parallel singularity refused (boundary)"
    return line + f"; {n_pieces} connected piece{'s' if n_pieces != 1 else ''} analysed"


def analyze(
    robot,
    frame: str | None = None,
    reference: str | None = None,
    rows=None,
    grid=50,
    seed=None,
    progress: bool = False,
    bounds=None,
    tol: float = DEFAULT_TOL,
    refine: bool = True,
    length: float | None = None,
    max_restarts: int = MAX_RESTARTS,
) -> Analysis:
    """Workspace, conditioning and singularities of a closed-loop robot on an actuated grid.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`, or a URDF/MJCF path (loaded
            with :func:`pkm.core.loader.load`; for bundled names use ``pkm.load``).
        frame: Task frame (its velocity and position are analysed); None: the
            robot's own task (``robot.task``: frame, reference and rows, the
            ``reference`` and ``rows`` given replacing its own).
        reference: Frame the task is measured in, or ``"world"``; None: ``"world"``
            with a ``frame`` given, else ``robot.task.reference``.
        rows: Task rows, any ordered subset of x y z rx ry rz (``"x,y,rz"`` or a
            sequence; aliases ``"xy"``, ``"xyz"``, ``"full"``), see :mod:`pkm.core.task`;
            None: ``"xy"`` with a ``frame`` given, else ``robot.task.axes``.
            The workspace measure is taken on the translational rows (two: area
            in m^2, three: volume in m^3).
        grid: Samples per actuated axis (int or one per axis).
        seed: Full configuration picking the assembly mode (default: the
            robot's default seed).
        progress: Draw a progress bar on stderr.
        bounds: ``{joint: (lo, hi)}`` sampling bounds (m or rad); required for
            joints with infinite limits.
        tol: Singularity threshold on the distances, in (0, 1).
        refine: Refine the best configuration with scipy (else the best sample).
        length: Characteristic length (m) scaling the angular rows in kappa
            (:meth:`pkm.core.task.Task.scale`); None uses them as they are.
        max_restarts: Most restarts from the seed for other connected pieces.

    Returns:
        :class:`Analysis`.

    Raises:
        PkmError: not a robot, bad frame, reference, rows, length, grid, bounds or tol (named),
            a frame that cannot move relative to the reference;
        UnreachableError: no sample of the grid closes (the message says what was tried).
    """
    from pkm.util.progress import Progress

    robot = _check_robot(robot)
    tol = _check_tol(tol)
    task = _check_task(robot, frame, reference, rows, length)
    frame, reference = task.frame, task.reference
    g = actuated_grid(robot, grid, bounds)
    bar = Progress(13, enabled=progress)
    marks = {"next": 1}

    def on_progress(done, total):
        while marks["next"] <= 10 and done >= marks["next"] * total / 10:
            bar.step(f"forward kinematics {done}/{total} samples")
            marks["next"] += 1

    t = {}
    t0 = time.perf_counter()
    S = continuation(robot, g, seed, progress=on_progress, max_restarts=max_restarts)
    assert S.side is not None and S.crossed is not None  # set by continuation
    if S.search is not None:
        S.search["seeded"] = seed is not None
    t["continuation"] = time.perf_counter() - t0
    solved = S.solved

    t0 = time.perf_counter()
    jac = task_jacobians(robot, S.q, solved, task)
    kappa = kappa_of(jac.J)
    kappa = np.where(jac.parallel, np.inf, kappa)
    pdist, prank = passive_distances(robot, S.q, solved, tol)
    classes = classify_samples(kappa, jac.parallel, pdist, prank, solved, tol)
    t["jacobians"] = time.perf_counter() - t0
    bar.step("Jacobians, kappa, singularities")

    ok = solved & np.isfinite(kappa)
    if not ok.any():
        raise PkmError(
            f"{robot.name}: the task Jacobian ({frame} in {reference}, rows {task.rows}) has lost rank "
            f"at every solved sample; choose other rows or frames"
        )
    t0 = time.perf_counter()
    coords = task.linear
    cidx = axis_indices(coords) if coords else ()
    P = task_points(robot, S.q, solved, frame, reference, cidx)
    square = jac.J.shape[1] == jac.J.shape[2]
    A_jac = area_jacobian(jac.J, solved, g.cell_volume) if coords == ("x", "y") and task.rows == "xy" else None
    bnd = boundary_mask(S.status, g.shape, SOLVED, BOUNDARY)
    pieces = _pieces(solved, g.shape)
    # corners usable for the measure: solved, away from a parallel singularity
    valid = solved & ~(classes.kind == 2)
    near_stop = _dilate(bnd, g.shape)
    occ = None
    per_piece: list = []
    if len(coords) in (2, 3) and P.shape[1]:
        reach = Reach(robot, frame, reference, cidx, g.lower, g.upper, tol)

        side = S.side

        def ghost(k, a, inner):
            qk = S.q[k]
            seed_g = qk
            if solved[inner] and inner != k:  # secant predictor: half a step beyond k, away from inner
                seed_g = pin.integrate(robot.model, qk, 0.5 * pin.difference(robot.model, S.q[inner], qk))
            try:
                q = robot.forward(a, seed=seed_g, restarts=0)
            except (UnreachableError, SingularityError, JointLimitError):
                return None
            if side[k] != 0 and reach.sign(q) != side[k]:
                return None  # across a parallel singularity
            if passive_far(q, qk):
                return None  # another assembly mode
            return reach.position(q)

        pas = np.asarray(robot.passive_idx_v, dtype=int)

        def passive_far(q, qk) -> bool:
            return bool(pas.size) and float(np.abs(pin.difference(robot.model, qk, q)[pas]).max()) > DEFAULT_MAX_JUMP

        res = occupancy(
            P,
            valid,
            g.shape,
            pieces=pieces,
            sides=S.side,
            near_stop=near_stop,
            Q=S.q,
            reach=reach if reach.ok else None,
            A=S.actuated,
            lower_a=g.lower,
            upper_a=g.upper,
            ghost=ghost,
            J=jac.J[:, [task.axes.index(c) for c in coords], :],
        )
        if res:
            per_piece = res
            occ = _union(res)
    piece_list = []
    for lab in range(1, int(pieces.max()) + 1):
        m = pieces == lab
        kk = np.where(m & ok, kappa, np.inf)
        kb = int(np.argmin(kk))
        o = per_piece[lab - 1] if per_piece else None
        piece_list.append(Piece(lab, int(m.sum()), o.measure if o else None, o.error if o else None, float(kk[kb]), kb))
    pairs = locus_pairs(jac.J, classes, g.shape, S.crossed, S.status, (SOLVED, BOUNDARY))
    lc = locus_points(pairs, S.actuated)
    lp = locus_points(pairs, P)
    if square:
        Jm = np.where(np.isfinite(jac.J), jac.J, 0.0)
        w = np.where(solved, np.abs(np.linalg.det(Jm)) * g.cell_volume, np.nan)
        weighting = "task_measure"
    else:
        w = np.where(solved, g.cell_volume, np.nan)
        weighting = "actuated_volume"
    G = gci(kappa, w)
    t["workspace"] = time.perf_counter() - t0
    bar.step("workspace and GCI")

    t0 = time.perf_counter()
    kk = np.where(ok, kappa, np.inf)
    kb = int(np.argmin(kk))
    if refine:
        best = refine_best(robot, S.q[kb], g.lower, g.upper, task)
    else:
        best = Best(S.actuated[kb].copy(), np.array(S.q[kb]), float(kappa[kb]), float(kappa[kb]), 0)
    t["refine"] = time.perf_counter() - t0
    bar.step("best-conditioned configuration")
    best_point = robot.frame_position(best.q, frame, reference)[list(cidx)] if cidx else np.zeros(0)
    return Analysis(
        robot.name,
        task,
        g,
        S,
        jac.J,
        kappa,
        P,
        tuple(coords),
        classes,
        lc,
        pairs,
        lp,
        bnd,
        A_jac,
        occ,
        tuple(piece_list),
        pieces,
        G,
        weighting,
        best,
        kb,
        best_point,
        _search_line(S, len(piece_list)),
        tol,
        t,
    )


def _dilate(mask: np.ndarray, shape) -> np.ndarray:
    """mask and its axis neighbours."""
    m = mask.reshape(shape)
    out = m.copy()
    for ax in range(len(shape)):
        a = [slice(None)] * len(shape)
        b = [slice(None)] * len(shape)
        a[ax], b[ax] = slice(0, -1), slice(1, None)
        out[tuple(a)] |= m[tuple(b)]
        out[tuple(b)] |= m[tuple(a)]
    return out.ravel()


def _union(parts: list[Occupancy]) -> Occupancy:
    """The occupancy of the union of pieces on one grid (error: the band of the union, plus untested cells)."""
    first = parts[0]
    mask = np.zeros_like(first.mask)
    for o in parts:
        mask |= o.mask
    if len(parts) == 1:
        return first
    n_in, n_out = _band(mask)
    cellm = first.cell**first.dim
    # each piece's error less its band term, plus the band term of the union
    own = sum(o.error - 3.0 * math.sqrt(sum(_band(o.mask)) / 12.0) * cellm for o in parts)
    return Occupancy(
        first.lower,
        first.cell,
        mask,
        float(max(own, 0.0) + 3.0 * math.sqrt((n_in + n_out) / 12.0) * cellm),
        sum(o.forward_cells for o in parts),
        sum(o.ik_cells for o in parts),
        sum(o.ik_tried for o in parts),
        any(o.ik_exhausted for o in parts),
        sum(o.correction for o in parts),
        sum(o.chord for o in parts),
    )
