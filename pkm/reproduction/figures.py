"""Matplotlib figures of the reproduction (PNG files; Agg backend, no display needed).

Each function draws one figure into ``path`` and returns the path. Axes are
labelled with units; angles in degrees. Figures of a design (workspaces,
condition maps) name it in their title when it is not the paper's; every
title is shrunk until it fits the figure's width, and the margins are fixed
per figure (no second layout pass: ``savefig`` draws once).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pkm.reproduction.naming import is_paper_design

__all__ = [
    "plot_case",
    "plot_error_ratio",
    "plot_abs_error",
    "plot_isotropic_designs",
    "plot_kappa_map",
    "plot_workspace_Wo",
    "plot_workspace_Wop",
]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


_DPI = 110


def _figure(figsize, left=0.12, right=0.97, bottom=0.1, top=0.9):
    """A figure with one axes and fixed margins (fractions of the figure)."""
    fig, ax = _plt().subplots(figsize=figsize)
    fig.subplots_adjust(left=left, right=right, bottom=bottom, top=top)
    return fig, ax


def _title(ax, text: str, design=None, fontsize: float = 12.0) -> None:
    """Set the title, adding the design's name when it is not the paper's, shrunk to fit the figure's width."""
    from pkm.reproduction.naming import design_label

    if design is not None and not is_paper_design(design):
        text += "\n" + design_label(design)
    t = ax.set_title(text, fontsize=fontsize)
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    for _ in range(10):  # at most 10 steps of 10 %
        e = t.get_window_extent(renderer)
        if e.x0 >= 2 and e.x1 <= fig.bbox.width - 2:  # inside the figure, 2 px to spare
            break
        t.set_fontsize(t.get_fontsize() * 0.9)


def _save(fig, path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=_DPI, pil_kwargs={"compress_level": 2})  # zlib level 2: ~2x faster than 6, files ~25 % larger
    _plt().close(fig)
    return path


def _extent(region):
    h = region.x[1] - region.x[0]
    return (region.x[0] - h / 2, region.x[-1] + h / 2, region.y[0] - h / 2, region.y[-1] + h / 2)


def _crop(ax, x, y, mask, margin=0.25):
    """Limit the axes to the inside of ``mask`` plus a margin (m)."""
    iy, ix = np.nonzero(mask)
    if ix.size:
        ax.set_xlim(x[ix].min() - margin, x[ix].max() + margin)
        ax.set_ylim(y[iy].min() - margin, y[iy].max() + margin)


def _slider_axes(ax, design, frame="world"):
    from pkm.paper.frames import slider_axes_world, table_rotation

    r1, r2, r3 = slider_axes_world(design)
    R = table_rotation(design)
    for i, (r, lim) in enumerate(zip((r1, r2), design.rho_limits[:2], strict=True)):
        a, b = lim[0] * r, lim[1] * r
        if frame == "table":
            a, b = a @ R, b @ R
        ax.plot([a[0], b[0]], [a[1], b[1]], lw=3, color="0.5", label="slider axes" if i == 0 else None)


def plot_workspace_Wo(ws, path) -> Path:
    """Fig. 4a: W_o in the world frame, with the slider axes."""
    fig, ax = _figure((6, 6.4), left=0.13, right=0.97, bottom=0.08, top=0.88)
    ax.imshow(ws.W_o.mask, origin="lower", extent=_extent(ws.W_o), cmap="Blues", alpha=0.6, vmin=0, vmax=1.5)
    b = ws.W_o.boundary()
    ax.plot(b[:, 0], b[:, 1], ",", color="navy")
    _slider_axes(ax, ws.design)
    ax.plot([], [], "s", color="tab:blue", alpha=0.6, label=f"W_o, area {ws.W_o.area:.4f} m²")
    ax.plot(0, 0, "k+", ms=12, label="O")
    ax.set(xlabel="x0 (m)", ylabel="y0 (m)", aspect="equal")
    paper = is_paper_design(ws.design)
    _title(
        ax,
        "Workspace W_o of the 2 dof Orthoglide (Fig. 4a)"
        if paper
        else "Workspace W_o of the 2 dof PKM (as the paper's Fig. 4a)",
        ws.design,
    )
    _crop(ax, ws.W_o.x, ws.W_o.y, ws.W_o.mask, 0.6)
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_workspace_Wop(ws, path) -> Path:
    """Fig. 4b: W_op on the workpiece (table frame), W_o at rho3 = 0 inside it, l_t."""
    fig, ax = _figure((6, 7.4), left=0.13, right=0.97, bottom=0.07, top=0.89)
    ax.imshow(ws.W_op.mask, origin="lower", extent=_extent(ws.W_op), cmap="Oranges", alpha=0.5, vmin=0, vmax=1.5)
    ax.imshow(
        np.where(ws.W_o_table.mask, 1.0, np.nan),
        origin="lower",
        extent=_extent(ws.W_o_table),
        cmap="Blues",
        alpha=0.7,
        vmin=0,
        vmax=1.5,
    )
    if ws.l_t_segment is not None:
        (xa, ya), (xb, yb) = ws.l_t_segment
        ax.plot([xa, xb], [ya, yb], "k-", lw=2, label=f"l_t = {ws.l_t:.4f} m")
    ax.plot([], [], "s", color="tab:orange", alpha=0.5, label=f"W_op, area {ws.W_op.area:.4f} m²")
    ax.plot([], [], "s", color="tab:blue", alpha=0.7, label=f"W_o (ρ3 = 0), area {ws.W_o.area:.4f} m²")
    ax.annotate("", xy=(0, 0.6), xytext=(0, 0), arrowprops=dict(arrowstyle="->", lw=2))
    ax.text(0.05, 0.3, "table axis y_T", fontsize=9)
    ax.set(xlabel="x_T (m)", ylabel="y_T (m)", aspect="equal")
    paper = is_paper_design(ws.design)
    _title(
        ax,
        (
            "Workspace W_op of the assisted PKM (Fig. 4b)"
            if paper
            else "Workspace W_op of the assisted PKM (as the paper's Fig. 4b)"
        )
        + f"\nΔρ3 = {ws.delta_rho3:g} m",
        ws.design,
    )
    _crop(ax, ws.W_op.x, ws.W_op.y, ws.W_op.mask, 0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_isotropic_designs(gamma2_deg, g1_plus_deg, g1_minus_deg, gamma2_max_deg, points, path) -> Path:
    """Fig. 6: gamma1 of the isotropic designs against gamma2 = gamma3 (eq. 18)."""
    fig, ax = _figure((6.5, 4.8), left=0.11, right=0.97, bottom=0.11, top=0.91)
    ax.plot(gamma2_deg, g1_plus_deg, label="γ1 = γ + acos(√(tan 2γ sin 2γ / 2))")
    ax.plot(gamma2_deg, g1_minus_deg, label="γ1 = γ − acos(√(tan 2γ sin 2γ / 2))")
    ax.axvline(gamma2_max_deg, color="k", ls="--", lw=1, label=f"domain limit γ = {gamma2_max_deg:.3f}°")
    for name, (g, g1) in points.items():
        ax.plot(g, g1, "o", ms=7, label=f"{name}: γ = {g:.4f}°, γ1 = {g1:.4f}°")
    ax.set(xlabel="γ2 = γ3 (deg)", ylabel="γ1 (deg)")
    _title(ax, "Isotropic designs of the assisted PKM (Fig. 6)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _plot_vs_alpha(studies, attr: str, ylabel: str, title: str, path) -> Path:
    fig, ax = _figure((6.5, 4.3), left=0.14, right=0.97, bottom=0.12, top=0.9)
    for name, st in studies.items():
        ax.plot(np.degrees(st.alpha), getattr(st, attr), label=name)
    ax.set(xlabel="α (deg)", ylabel=ylabel)
    _title(ax, title)
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_error_ratio(studies, path) -> Path:
    """Fig. 11 (left): ratio of relative errors against alpha, per case."""
    return _plot_vs_alpha(
        studies, "ratio", "(|x_r−x_e|/|x_r|) / (|ρ̇_e−ρ̇_r|/|ρ̇_r|)", "Ratio of relative errors (Fig. 11)", path
    )


def plot_abs_error(studies, path) -> Path:
    """Fig. 11 (right): absolute velocity error eps_x against alpha, per case."""
    return _plot_vs_alpha(studies, "abs_error", "ε_x = |x_r − x_e| (m/s)", "Absolute velocity error (Fig. 11)", path)


def plot_kappa_map(kmap, which, loci, case_points, segment, path) -> Path:
    """kappa_o or kappa_op over W_o (log colour scale), singularity loci, the cases' C."""
    from matplotlib.colors import LogNorm

    k = getattr(kmap, which)
    fig, ax = _figure((6.8, 6.4), left=0.1, right=0.97, bottom=0.08, top=0.88)
    h = kmap.x[1] - kmap.x[0]
    ext = (kmap.x[0] - h / 2, kmap.x[-1] + h / 2, kmap.y[0] - h / 2, kmap.y[-1] + h / 2)
    finite = np.where(np.isfinite(k), k, np.nan)
    im = ax.imshow(finite, origin="lower", extent=ext, cmap="viridis", norm=LogNorm(vmin=1, vmax=20))
    fig.colorbar(im, ax=ax, label=("κ_o" if which == "kappa_o" else "κ_op") + " (log scale)")
    X, Y = np.meshgrid(loci["x"], loci["y"])
    styles = [
        ("signed_parallel", "red", "parallel singularity"),
        ("serial_AC", "orange", "serial (AC)"),
        ("serial_BC", "magenta", "serial (BC)"),
    ]
    for key, col, lab in styles:
        fld = loci[key]
        if np.nanmin(fld) < 0 < np.nanmax(fld):
            ax.contour(X, Y, fld, levels=[0], colors=col, linewidths=1.2)
        ax.plot([], [], color=col, label=lab)
    if segment is not None and which == "kappa_o":
        e = segment.endpoints
        ax.plot(e[:, 0], e[:, 1], "w--", lw=2, label=f"κ_o = 1 segment ({segment.angle_deg:.1f}°)")
    for name, c in case_points.items():
        ax.plot(c[0], c[1], "o", ms=7, mec="k", label=name)
    ax.set(xlabel="x0 (m)", ylabel="y0 (m)", aspect="equal")
    alone = "Orthoglide" if abs(kmap.design.gamma1_deg - 45) < 1e-9 else "2 dof PKM"
    _title(ax, (f"κ_o ({alone} alone)" if which == "kappa_o" else "κ_op (assisted PKM)") + " over W_o", kmap.design)
    _crop(ax, kmap.x, kmap.y, kmap.inside, 0.3)
    ax.legend(fontsize=7, loc="lower left")
    return _save(fig, path)


def plot_case(case, path) -> Path:
    """The mechanism in a case's configuration: slider axes, sliders, links, C, table axis."""
    from pkm.paper.analytic import forward_c
    from pkm.paper.frames import slider_axes_world

    d = case.design
    r1, r2, r3 = slider_axes_world(d)
    rho1, rho2, rho3 = case.rho
    A, B = rho1 * r1, rho2 * r2
    C = forward_c(d, rho1, rho2)
    fig, ax = _figure((6, 6.3), left=0.13, right=0.97, bottom=0.08, top=0.88)
    _slider_axes(ax, d)
    ax.plot([-1.2 * r3[0], 1.2 * r3[0]], [-1.2 * r3[1], 1.2 * r3[1]], ":", color="tab:brown", lw=2, label="table axis")
    ax.plot([A[0], C[0]], [A[1], C[1]], "-", color="tab:orange", lw=4, label="link AC")
    ax.plot([B[0], C[0]], [B[1], C[1]], "-", color="tab:green", lw=4, label="link BC")
    for P, n in ((A, "A"), (B, "B"), (C, "C")):
        ax.plot(P[0], P[1], "ko", ms=6)
        ax.annotate(n, P, textcoords="offset points", xytext=(6, 6))
    ax.plot(0, 0, "k+", ms=12)
    g1, g2, g3 = case.gamma_deg
    ax.set(xlabel="x0 (m)", ylabel="y0 (m)", aspect="equal")
    _title(
        ax,
        f"The paper's case {case.number}: γ1 = {g1:.2f}°, γ2 = {g2:.4f}°, γ3 = {g3:.4f}°\n"
        f"ρ = ({rho1:.4f}, {rho2:.4f}, {rho3:.4f}) m, κ_op = {case.kappa_op:.4f}, κ_o = {case.kappa_o:.4f}",
    )
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    lim = 1.7
    ax.set_xlim(-lim, lim * 0.8)
    ax.set_ylim(-lim, lim * 0.8)
    return _save(fig, path)
