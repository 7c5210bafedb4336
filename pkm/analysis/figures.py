"""Figures of an analysis (PNG, matplotlib Agg backend): workspace, kappa map, best configuration.

Task coordinates in m (the first two task coordinates are drawn); actuated
values in their joint units (m or rad).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

__all__ = ["FIGURES", "plot_best", "plot_kappa_map", "plot_workspace", "write_figures"]

#: Figure files written by :func:`write_figures`, in order.
FIGURES = ("workspace.png", "kappa_map.png", "best_configuration.png")


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    _plt().close(fig)
    return path


def _task_labels(a):
    ref = a.reference
    return f"x in {ref} (m)", f"y in {ref} (m)"


def plot_workspace(a, path) -> Path:
    """Reached task points, the task-grid image and the boundary samples, with the area."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 6))
    tg = a.task_grid
    if tg is not None:
        h = tg.cell
        ax.imshow(
            tg.mask,
            origin="lower",
            cmap="Blues",
            alpha=0.5,
            vmin=0,
            vmax=1.5,
            extent=(tg.x[0] - h / 2, tg.x[-1] + h / 2, tg.y[0] - h / 2, tg.y[-1] + h / 2),
        )
    ok = a.samples.solved
    P = a.points
    ax.plot(P[ok, 0], P[ok, 1], ".", ms=1, color="tab:blue", label=f"{int(ok.sum())} closed samples")
    if a.boundary.any():
        ax.plot(
            P[a.boundary, 0],
            P[a.boundary, 1],
            ".",
            ms=3,
            color="tab:red",
            label="last closed samples before the boundary",
        )
    area = a.workspace_area
    title = f"Workspace of {a.robot} ({a.frame})"
    if area is not None:
        title += f": area {area:.4f} m²"
        if tg is not None and a.area_jacobian is not None:
            title += f"\n(|det J| integral {a.area_jacobian:.4f}, task grid {tg.area:.4f} m²)"
    xl, yl = _task_labels(a)
    ax.set(xlabel=xl, ylabel=yl, title=title, aspect="equal")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_kappa_map(a, path) -> Path:
    """kappa over the task points (and over the actuated grid for two actuators), with singular loci."""
    plt = _plt()
    two = len(a.grid.shape) == 2
    fig, axes = plt.subplots(1, 2 if two else 1, figsize=(12 if two else 6.5, 5.5), squeeze=False)
    ok = a.samples.solved & np.isfinite(a.kappa)
    lk = np.log10(np.where(ok, a.kappa, np.nan))
    vmax = float(np.nanpercentile(lk, 98)) if ok.any() else 1.0
    ax = axes[0, 0]
    P = a.points
    sc = ax.scatter(P[ok, 0], P[ok, 1], c=lk[ok], s=2, cmap="viridis_r", vmin=0, vmax=max(vmax, 1e-3))
    fig.colorbar(sc, ax=ax, label="log10 kappa")
    sing = a.classes.kind
    for code, colour, name in ((1, "tab:orange", "serial"), (2, "tab:red", "parallel")):
        m = sing == code
        if m.any():
            ax.plot(P[m, 0], P[m, 1], "x", color=colour, ms=5, label=f"{name} singular samples")
        lp = a.loci_points.get(name)
        if lp is not None and len(lp):
            ax.plot(lp[:, 0], lp[:, 1], ".", ms=2, color=colour, label=f"{name} locus")
    ax.plot(*a.best_point[:2], "k*", ms=12, label=f"best kappa = {a.best.kappa:.4g}")
    xl, yl = _task_labels(a)
    ax.set(xlabel=xl, ylabel=yl, title=f"kappa of the task Jacobian ({a.rows})", aspect="equal")
    ax.legend(loc="best", fontsize=8)
    if two:
        ax = axes[0, 1]
        g = a.grid
        img = lk.reshape(g.shape).T
        im = ax.imshow(
            img,
            origin="lower",
            cmap="viridis_r",
            vmin=0,
            vmax=max(vmax, 1e-3),
            aspect="auto",
            extent=(g.lower[0], g.upper[0], g.lower[1], g.upper[1]),
        )
        fig.colorbar(im, ax=ax, label="log10 kappa")
        for name, colour in (("serial", "tab:orange"), ("parallel", "tab:red")):
            L = a.loci.get(name)
            if L is not None and len(L):
                ax.plot(L[:, 0], L[:, 1], ".", ms=2, color=colour, label=f"{name} locus")
        bnd = a.samples.status == 2
        if bnd.any():
            B = a.samples.actuated[bnd]
            ax.plot(B[:, 0], B[:, 1], "s", ms=2, mfc="none", color="tab:red", label="continuation stopped")
        ax.plot(*a.best.actuated[:2], "k*", ms=12)
        ax.set(xlabel=f"{g.names[0]}", ylabel=f"{g.names[1]}", title="kappa over the actuated grid")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def plot_best(a, robot, path) -> Path:
    """The best-conditioned configuration as a stick figure (joint origins, x-y of the world frame)."""
    plt = _plt()
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(a.best.q, float))
    fig, ax = plt.subplots(figsize=(6, 6))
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
    act = ", ".join(f"{n} = {v:.4g}" for n, v in zip(robot.actuated, a.best.actuated, strict=False))
    ax.set(
        xlabel="x0 (m)", ylabel="y0 (m)", title=f"Best-conditioned configuration of {a.robot}\n{act}", aspect="equal"
    )
    ax.legend(loc="best", fontsize=8)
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
