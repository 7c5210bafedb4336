"""Figures of an analysis (PNG, matplotlib Agg backend): workspace, kappa map, best configuration.

Task coordinates in m (the task's translational rows, in the reference frame);
actuated values in their joint units (m or rad), written with the unit on every axis
and in every title. A three-dimensional workspace is drawn as one projection per pair
of task coordinates, the third as colour. Layouts are matplotlib's constrained
layout (labels and colour bars do not overlap).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pinocchio as pin

__all__ = ["FIGURES", "fmt_value", "plot_best", "plot_kappa_map", "plot_workspace", "write_figures"]

#: Figure files written by :func:`write_figures`, in order.
FIGURES = ("workspace.png", "kappa_map.png", "best_configuration.png")


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=100)
    _plt().close(fig)
    return path


def fmt_value(v: float, unit: str, scale: float = 1.0) -> str:
    """``v`` with 4 significant digits and its unit; values below 1e-6 of ``scale`` (the sampled range:
    numerical noise of the search) are written 0."""
    v = float(v)
    if abs(v) < 1e-6 * max(abs(scale), 1.0):
        v = 0.0
    return f"{v:.4g} {unit}"


def _label(a, i: int) -> str:
    return f"{a.coords[i]} in {a.reference} (m)"


def _pairs(a) -> list[tuple[int, int]]:
    d = len(a.coords)
    return [(0, 1)] if d <= 2 else list(itertools.combinations(range(d), 2))


def _measure_title(a) -> str:
    m, e = a.measure, a.measure_error
    if m is None:
        return ""
    unit = "m²" if len(a.coords) == 2 else "m³"
    word = "area" if len(a.coords) == 2 else "volume"
    return f"{word} {m:.4g} ± {e:.2g} {unit}"


def plot_workspace(a, path) -> Path:
    """The reached task points: the occupancy grid (or its projections, the third coordinate as colour)."""
    plt = _plt()
    d = len(a.coords)
    pairs = _pairs(a) if d >= 2 else []
    n = max(1, len(pairs))
    fig, axes = plt.subplots(1, n, figsize=(6 * n, 6), squeeze=False, layout="constrained")
    occ = a.occupancy
    ok = a.samples.solved
    P = a.points
    for ax, (i, j) in zip(axes[0], pairs, strict=False):
        if occ is not None:
            h = occ.cell
            ext = (
                occ.lower[i],
                occ.lower[i] + h * occ.mask.shape[i],
                occ.lower[j],
                occ.lower[j] + h * occ.mask.shape[j],
            )
            if d == 2:
                ax.imshow(occ.mask.T, origin="lower", cmap="Blues", alpha=0.5, vmin=0, vmax=1.5, extent=ext)
            else:
                k = ({0, 1, 2} - {i, j}).pop()
                c = occ.centres(k)
                shape = [1, 1, 1]
                shape[k] = c.size
                val = np.where(occ.mask, c.reshape(shape), -np.inf).max(axis=k)
                img = np.where(np.isfinite(val), val, np.nan)
                im = ax.imshow(img.T, origin="lower", cmap="viridis", extent=ext)
                fig.colorbar(im, ax=ax, label=f"highest {_label(a, k)}", shrink=0.8)
        ax.plot(P[ok, i], P[ok, j], ".", ms=1, color="tab:blue", label=f"{int(ok.sum())} closed samples")
        if a.boundary.any():
            ax.plot(
                P[a.boundary, i], P[a.boundary, j], ".", ms=3, color="tab:red", label="last closed before the boundary"
            )
        ax.set(xlabel=_label(a, i), ylabel=_label(a, j), aspect="equal")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    title = f"Workspace of {a.robot} ({a.frame})"
    mt = _measure_title(a)
    if mt:
        title += ": " + mt
    if len(a.pieces) > 1:
        title += f", {len(a.pieces)} pieces"
    fig.suptitle(title)
    return _save(fig, path)


def plot_kappa_map(a, path) -> Path:
    """kappa over the task points (each pair of task coordinates) and over the actuated grid for two
    actuators, with singular samples and loci."""
    plt = _plt()
    g = a.grid
    two = len(g.shape) == 2
    pairs = _pairs(a) if len(a.coords) >= 2 else []
    n = len(pairs) + (1 if two else 0)
    fig, axes = plt.subplots(1, max(n, 1), figsize=(6.5 * max(n, 1), 5.5), squeeze=False, layout="constrained")
    ok = a.samples.solved & np.isfinite(a.kappa)
    lk = np.log10(np.where(ok, a.kappa, np.nan))
    vmax = max(float(np.nanpercentile(lk, 98)) if ok.any() else 1.0, 1e-3)
    P = a.points
    sing = a.classes.kind
    for ax, (i, j) in zip(axes[0], pairs, strict=False):
        sc = ax.scatter(P[ok, i], P[ok, j], c=lk[ok], s=2, cmap="viridis_r", vmin=0, vmax=vmax)
        for code, colour, name in ((1, "tab:orange", "serial"), (2, "tab:red", "parallel")):
            m = sing == code
            if m.any():
                ax.plot(P[m, i], P[m, j], "x", color=colour, ms=5, label=f"{name} singular samples")
            lp = a.loci_points.get(name)
            if lp is not None and len(lp):
                ax.plot(lp[:, i], lp[:, j], ".", ms=2, color=colour, label=f"{name} locus")
        if a.best_point.size > max(i, j):
            ax.plot(a.best_point[i], a.best_point[j], "k*", ms=12, label=f"best kappa = {a.best.kappa:.4g}")
        ax.set(xlabel=_label(a, i), ylabel=_label(a, j), aspect="equal")
        ax.legend(loc="upper right", fontsize=8)
    if pairs:
        fig.colorbar(sc, ax=axes[0, : len(pairs)].tolist(), label="log10 kappa (1)", shrink=0.8)
    if two:
        ax = axes[0, len(pairs)]
        img = lk.reshape(g.shape).T
        im = ax.imshow(
            img,
            origin="lower",
            cmap="viridis_r",
            vmin=0,
            vmax=vmax,
            aspect="auto",
            extent=(g.lower[0], g.upper[0], g.lower[1], g.upper[1]),
        )
        fig.colorbar(im, ax=ax, label="log10 kappa (1)", shrink=0.8)
        for name, colour in (("serial", "tab:orange"), ("parallel", "tab:red")):
            L = a.loci.get(name)
            if L is not None and len(L):
                ax.plot(L[:, 0], L[:, 1], ".", ms=2, color=colour, label=f"{name} locus")
        bnd = a.samples.status == 2
        if bnd.any():
            B = a.samples.actuated[bnd]
            ax.plot(B[:, 0], B[:, 1], "s", ms=2, mfc="none", color="tab:red", label="continuation stopped")
        ax.plot(*a.best.actuated[:2], "k*", ms=12)
        u = g.units or ("", "")
        ax.set(xlabel=f"{g.names[0]} ({u[0]})", ylabel=f"{g.names[1]} ({u[1]})", title="over the actuated grid")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"kappa of the task Jacobian of {a.robot} (rows {a.rows})")
    return _save(fig, path)


def plot_best(a, robot, path) -> Path:
    """The best-conditioned configuration as a stick figure (joint origins, x-y of the world frame)."""
    plt = _plt()
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(a.best.q, float))
    fig, ax = plt.subplots(figsize=(6, 6), layout="constrained")
    for j in range(1, model.njoints):
        p = data.oMi[j].translation
        par = data.oMi[model.parents[j]].translation
        ax.plot([par[0], p[0]], [par[1], p[1]], "-", color="0.4", lw=2)
        ax.plot(p[0], p[1], "o", color="tab:blue" if model.names[j] in robot.actuated else "0.2", ms=5)
    for f in model.frames:  # segments from each frame's joint to the frame (links ending in closure points)
        if f.type == pin.FrameType.BODY or f.type == pin.FrameType.OP_FRAME:
            fid = model.getFrameId(f.name, f.type)
            p = data.oMf[fid].translation
            o = data.oMi[f.parentJoint].translation
            ax.plot([o[0], p[0]], [o[1], p[1]], "-", color="0.6", lw=1)
    fid = robot.frame_id(a.frame) if hasattr(robot, "frame_id") else model.getFrameId(a.frame)
    t = data.oMf[fid].translation
    ax.plot(t[0], t[1], "k*", ms=14, label=f"{a.frame}, kappa = {a.best.kappa:.6g}")
    ax.plot([], [], "o", color="tab:blue", label="actuated joints")
    units = a.grid.units or ("",) * len(a.best.actuated)
    span = np.maximum(np.abs(a.grid.lower), np.abs(a.grid.upper))
    act = ", ".join(
        f"{n} = {fmt_value(v, u, s)}" for n, v, u, s in zip(robot.actuated, a.best.actuated, units, span, strict=False)
    )
    ax.set(xlabel="x in world (m)", ylabel="y in world (m)", aspect="equal")
    ax.set_title(f"Best-conditioned configuration of {a.robot}\n{act}", fontsize=10, wrap=True)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def write_figures(a, robot, folder) -> list[Path]:
    """Write :data:`FIGURES` into ``folder``."""
    folder = Path(folder)
    return [
        plot_workspace(a, folder / FIGURES[0]),
        plot_kappa_map(a, folder / FIGURES[1]),
        plot_best(a, robot, folder / FIGURES[2]),
    ]
