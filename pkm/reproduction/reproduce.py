"""``pkm-kinematics reproduce``: every number and figure of the paper, recomputed.

Writes PNG figures, ``report.json`` and ``report.md`` into an output folder.
The paper's three cases, its isotropic designs (Fig. 6) and its velocity-error
study (Fig. 11) are always the paper's; the workspaces (Fig. 4) and condition
maps are those of the design studied (default the paper's). The report names
that design, and compares with the paper's printed numbers only what applies
to it.
Files are written into a staging folder first and moved into place only when
everything succeeded, ``report.json`` last, so a failed run never leaves a
report that looks complete.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from pkm.describe.bundled import load_design
from pkm.errors import PkmError
from pkm.paper.design import Design
from pkm.reproduction.cases import cases
from pkm.reproduction.condition import condition_map, isotropic_continuum
from pkm.reproduction.drawer import FigureDrawer
from pkm.reproduction.error_study import RHO_P, error_study
from pkm.reproduction.isotropy import GAMMA2_MAX, gamma1_isotropic, isotropy_residual
from pkm.reproduction.naming import PAPER_DESIGN, design_label, design_parameters, is_paper_design
from pkm.reproduction.singularity import classify, loci
from pkm.reproduction.workspace import area_by_jacobian, grid_error, workspace
from pkm.util.progress import Progress
from pkm.util.staging import staged_output

__all__ = ["FIGURES", "reproduce"]

#: The PNG files written, in order.
FIGURES = (
    "fig4a_workspace_Wo.png",
    "fig4b_workspace_Wop.png",
    "fig6_isotropic_designs.png",
    "fig11_error_ratio.png",
    "fig11_abs_error.png",
    "kappa_o_map.png",
    "kappa_op_map.png",
    "case1.png",
    "case2.png",
    "case3.png",
)

# numbers printed in the paper (docs/model.md sections 6 and 5)
_PRINTED = {
    "1": {"J_op": [[-0.7071, 0.7071, 0], [-0.7071, -0.7071, -1]], "kappa_op": 1.4142, "gamma": 45.0, "rho": 1.0},
    "2": {"J_op": [[-0.9127, 0.9127, 0], [-0.5771, -0.5771, -1]], "kappa_op": 1.0, "gamma": 32.3049, "rho": 0.7559},
    "3": {"J_op": [[-0.8660, 0.8660, 0], [-0.5, -0.5, -1]], "kappa_op": 1.0, "gamma": 30.0, "rho": 0.5774},
}


def _agree(printed, computed, decimals: int) -> bool:
    return bool(np.array_equal(np.round(np.asarray(computed, float), decimals) + 0.0, np.asarray(printed, float)))


def _finite(x):
    """JSON-safe: nan/inf become None (documented in the report); floats written at 12 significant
    digits, so that 60 deg reads 60, not 59.99999999999996 (the computations' rounding)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, np.ndarray):
        return _finite(x.tolist())
    if isinstance(x, (float, np.floating)):
        return float(f"{float(x):.12g}") + 0.0 if math.isfinite(x) else None  # + 0.0: no -0
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def reproduce(
    out="paper-results",
    design: Design | None = None,
    progress: bool = True,
    cell: float = 0.005,
    map_resolution: int = 401,
    *,
    force: bool = False,
) -> dict:
    """Recompute the paper and write figures and reports into ``out``.

    Args:
        out: Output folder (created if needed).
        design: Design whose workspace and condition maps are studied (default
            the paper's: gamma1 = theta1 = 45 deg, L = 1 m, its limits). The
            three cases are always the paper's.
        progress: Draw a progress bar on stderr.
        cell: Workspace grid cell, m.
        map_resolution: Points per axis of the condition maps, in [2, 2000].
        force: Replace files of the same name that pkm-kinematics did not write in ``out``.

    Returns:
        The report (the content of ``report.json``).

    Raises:
        PkmError: bad arguments, unwritable ``out``, a file of the user's (or a
            folder) in the way; nothing is written then (also on Ctrl-C).
    """
    from pkm.reproduction import figures as F

    design = Design() if design is None else design
    if not isinstance(design, Design):
        raise PkmError(f"design must be a pkm Design, got {type(design).__name__}")
    cell = _bounded_float("cell", cell, 1e-3, 0.1)
    map_resolution = _bounded_int("map_resolution", map_resolution, 2, 2000)
    t_start = time.perf_counter()
    with (
        Progress(len(FIGURES) + 4, enabled=bool(progress)) as bar,
        staged_output(out, [*FIGURES, "report.md", "report.json"], force=force) as stage,
    ):
        with FigureDrawer(F) as drawer:  # figures drawn in worker processes beside the computations
            report = _compute_and_draw(stage, design, bar, cell, map_resolution, drawer)
        report["seconds"] = round(time.perf_counter() - t_start, 2)
        (stage / "report.md").write_text(_markdown(report))
        (stage / "report.json").write_text(json.dumps(_finite(report), indent=2, allow_nan=False))
        bar.step("report.json, report.md")
    return report


def _bounded_float(name: str, v, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not lo <= v <= hi:
        raise PkmError(f"{name} must be a number in [{lo:g}, {hi:g}], got {str(v)[:40]}")
    return float(v)


def _bounded_int(name: str, v, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
        raise PkmError(f"{name} must be an integer in [{lo}, {hi}], got {str(v)[:40]}")
    return int(v)


def _compute_and_draw(stage: Path, design: Design, bar: Progress, cell: float, res: int, F) -> dict:
    rep: dict = {
        "design": design_parameters(design),
        "paper_design": design_parameters(PAPER_DESIGN),
        "figures": _figure_list(design),
    }

    # -- cases, both methods --------------------------------------------------------
    cs = cases()
    rep["cases"] = {}
    for c in cs:
        robot = load_design(c.design)
        Jg = robot.jacobian(robot.forward(c.rho))
        sing = classify(c.design, c.gamma2, c.gamma3)
        rep["cases"][str(c.number)] = {
            "title": c.title,
            "gamma_deg": c.gamma_deg,
            "rho": list(c.rho),
            "J_op": c.J_op.tolist(),
            "J_op_generic": Jg.tolist(),
            "generic_minus_closed_form_max": float(np.abs(Jg - c.J_op).max()),
            "kappa_op": c.kappa_op,
            "kappa_o": c.kappa_o,
            "K_isotropy_residual": float(isotropy_residual(c.design.gamma1, c.gamma2, c.gamma3)),
            "singularity": {"kind": sing.kind, "distances": sing.distances},
        }
    bar.step("cases 1-3 (closed form and generic)")

    # the condition maps and the case figures take the longest to draw: hand them out first
    km = condition_map(design, res)
    seg = isotropic_continuum(km) if abs(design.gamma1 - math.pi / 4) < 1e-12 else None
    lo = loci(design, res)
    bar.step("condition maps, singularity loci")
    from pkm.paper.analytic import forward_c

    pts = {}
    for c in cs:
        if c.design.gamma1 == design.gamma1 and c.design.theta1 == design.theta1:
            pts[f"case {c.number}"] = forward_c(design, c.rho[0], c.rho[1])
    F.plot_kappa_map(km, "kappa_o", lo, pts, seg, stage / "kappa_o_map.png")
    bar.step("kappa_o_map.png")
    F.plot_kappa_map(km, "kappa_op", lo, pts, seg, stage / "kappa_op_map.png")
    bar.step("kappa_op_map.png")
    for c in cs:
        F.plot_case(c, stage / f"case{c.number}.png")
        bar.step(f"case{c.number}.png")

    # -- isotropy -------------------------------------------------------------------
    g = np.linspace(1e-3, GAMMA2_MAX, 200)
    gp, gm = gamma1_isotropic(g)
    rep["isotropy"] = {
        "gamma2_max_deg": math.degrees(GAMMA2_MAX),
        "gamma2_deg": np.degrees(g).tolist(),
        "gamma1_plus_deg": np.degrees(gp).tolist(),
        "gamma1_minus_deg": np.degrees(gm).tolist(),
        "curve_max_K_residual": float(np.nanmax(isotropy_residual(gp, g, g))),
        "case2_from_min_kappa_search_deg": cs[1].gamma_deg,
        "case3_from_isotropic_design_search_deg": cs[2].gamma_deg,
    }
    F.plot_isotropic_designs(
        np.degrees(g),
        np.degrees(gp),
        np.degrees(gm),
        math.degrees(GAMMA2_MAX),
        {"case 2": (cs[1].gamma_deg[1], 45.0), "case 3": (cs[2].gamma_deg[1], cs[2].gamma_deg[0])},
        stage / "fig6_isotropic_designs.png",
    )
    bar.step("isotropic designs (Fig. 6)")

    # -- workspace ------------------------------------------------------------------
    ws = workspace(design, cell)
    grid_err = grid_error(design, cell, ws)
    rep["workspace"] = {
        "area_Wo": ws.W_o.area,
        "area_Wop": ws.W_op.area,
        "l_t": ws.l_t,
        "width_across_table_axis": ws.width,
        "delta_rho3": ws.delta_rho3,
        "formula_area": ws.formula_area,
        "formula_error": ws.formula_error,
        "grid_error_bound": grid_err,
        "area_Wo_by_jacobian_integral": area_by_jacobian(design, 1000),
        "cell": cell,
    }
    bar.step("workspaces W_o, W_op")
    F.plot_workspace_Wo(ws, stage / "fig4a_workspace_Wo.png")
    bar.step("fig4a_workspace_Wo.png")
    F.plot_workspace_Wop(ws, stage / "fig4b_workspace_Wop.png")
    bar.step("fig4b_workspace_Wop.png")

    # -- error study ------------------------------------------------------------------
    studies = {f"case {c.number}": error_study(c.J_op) for c in cs}
    rep["error_study"] = {}
    for c in cs:
        st = studies[f"case {c.number}"]
        rep["error_study"][str(c.number)] = {
            "abs_error_min": float(st.abs_error.min()),
            "abs_error_max": float(st.abs_error.max()),
            "ratio_min": float(st.ratio.min()),
            "ratio_max": float(st.ratio.max()),
            "J_rho_p_norm": float(np.linalg.norm(c.J_op @ np.array(RHO_P))),
        }
    e = {k: studies[f"case {k}"].abs_error for k in (1, 2, 3)}
    rep["error_study"]["ordering"] = {
        "case3_lowest_at_every_alpha": bool(np.all(e[3] < e[2]) and np.all(e[3] < e[1])),
        "case2_second_at_every_alpha": bool(np.all(e[2] < e[1])),
        "cases_2_3_closer_than_2_1": bool(np.all(np.abs(e[2] - e[3]) < np.abs(e[2] - e[1]))),
        "rho_p_norm": float(np.linalg.norm(RHO_P)),
        "n_alpha": int(studies["case 1"].alpha.size),
    }
    F.plot_error_ratio(studies, stage / "fig11_error_ratio.png")
    bar.step("fig11_error_ratio.png")
    F.plot_abs_error(studies, stage / "fig11_abs_error.png")
    bar.step("fig11_abs_error.png")

    # -- condition maps, singularity loci (computed and drawn first: the largest figures) ----
    rep["condition_maps"] = {
        "resolution": res,
        "kappa_o_min": float(np.nanmin(km.kappa_o)),
        "kappa_op_min": float(np.nanmin(km.kappa_op)),
        "isotropic_segment": None
        if seg is None
        else {
            "angle_deg": seg.angle_deg,
            "endpoints": seg.endpoints.tolist(),
            "length": seg.length,
            "max_offset": seg.max_offset,
            "points": int(len(seg.points)),
        },
    }
    rep["paper_checks"], rep["design_findings"], rep["paper_checks_not_applicable"] = _checks(rep, design)
    rep["all_agree"] = all(chk["agree"] for chk in rep["paper_checks"])
    return rep


#: What each figure shows: the paper's cases and designs, or the design studied.
_FIGURE_SCOPE = {
    "fig4a_workspace_Wo.png": ("design", "workspace W_o of the 2 dof PKM without the table (Fig. 4a)"),
    "fig4b_workspace_Wop.png": ("design", "workspace W_op of the assisted PKM on the table (Fig. 4b)"),
    "fig6_isotropic_designs.png": ("paper", "isotropic designs, eq. (18) (Fig. 6)"),
    "fig11_error_ratio.png": ("paper", "ratio of relative velocity errors of the three cases (Fig. 11)"),
    "fig11_abs_error.png": ("paper", "absolute velocity error of the three cases (Fig. 11)"),
    "kappa_o_map.png": ("design", "κ_o over W_o, singularity loci"),
    "kappa_op_map.png": ("design", "κ_op over W_o, singularity loci"),
    "case1.png": ("paper", "case 1: the Orthoglide's isotropic configuration"),
    "case2.png": ("paper", "case 2: isotropic configuration of the assisted Orthoglide"),
    "case3.png": ("paper", "case 3: the isotropic design"),
}


def _figure_list(design: Design) -> list[dict]:
    name = design_label(design)
    return [
        {"file": f, "shows": what, "design": name if scope == "design" else "the paper's design"}
        for f, (scope, what) in _FIGURE_SCOPE.items()
    ]


def _checks(rep: dict, design: Design) -> tuple[list[dict], list[dict], list[dict]]:
    """The comparisons with the paper that apply to ``design``, this design's findings, and what does not apply.

    Each check has ``scope``: ``"paper's cases"`` (computed on the paper's own
    cases and designs, valid whatever design is studied) or ``"design"``
    (computed on the paper's design studied). For another design, the
    workspace and continuum relations become findings (``expected``,
    ``computed``, ``holds``): the paper prints nothing for that design.
    """
    out: list[dict] = []
    findings: list[dict] = []
    not_applicable: list[dict] = []
    paper = is_paper_design(design)

    def add(what, printed, computed, agree, note="", scope="paper's cases"):
        out.append(
            {
                "quantity": what,
                "paper": printed,
                "computed": computed,
                "agree": bool(agree),
                "note": note,
                "scope": scope,
            }
        )

    def find(what, expected, computed, holds, note=""):
        findings.append(
            {"quantity": what, "expected": expected, "computed": computed, "holds": bool(holds), "note": note}
        )

    for k, eq in (("1", "19"), ("2", "20"), ("3", "21")):
        c = rep["cases"][k]
        p = _PRINTED[k]
        add(f"J_op of case {k} (eq. {eq})", p["J_op"], np.round(c["J_op"], 4).tolist(), _agree(p["J_op"], c["J_op"], 4))
        add(f"kappa_op of case {k}", p["kappa_op"], round(c["kappa_op"], 4), _agree(p["kappa_op"], c["kappa_op"], 4))
        add(
            f"gamma2 = gamma3 of case {k} (deg)",
            p["gamma"],
            round(c["gamma_deg"][1], 4),
            _agree(p["gamma"], c["gamma_deg"][1], 4) and abs(c["gamma_deg"][1] - c["gamma_deg"][2]) < 1e-9,
        )
        r = c["rho"][0]
        ok4 = _agree(p["rho"], r, 4)
        add(
            f"rho1 = rho2 of case {k} (m)",
            p["rho"],
            round(r, 5),
            ok4 or abs(r - p["rho"]) <= 1.5e-4,
            "" if ok4 else f"last printed digit differs: sin(32.3049°)/sin(45°) = {r:.5f}",
        )
    c1 = rep["cases"]["1"]
    add(
        "Orthoglide's isotropic configuration: kappa_o = 1 but not isotropic with the table (kappa_op != 1)",
        "kappa_o = 1, kappa_op = 1.4142",
        f"kappa_o = {c1['kappa_o']:.4f}, kappa_op = {c1['kappa_op']:.4f}",
        abs(c1["kappa_o"] - 1) < 1e-9 and abs(c1["kappa_op"] - math.sqrt(2)) < 1e-9,
    )
    g2max = rep["isotropy"]["gamma2_max_deg"]
    add("isotropy domain: gamma2 = gamma3 <= (deg)", 32.765, round(g2max, 3), _agree(32.765, g2max, 3))
    add(
        "|rho_p| (m/s)",
        0.866,
        round(rep["error_study"]["ordering"]["rho_p_norm"], 3),
        _agree(0.866, rep["error_study"]["ordering"]["rho_p_norm"], 3),
    )
    o = rep["error_study"]["ordering"]
    add(
        "Fig. 11: case 3 has the lowest eps_x at every alpha",
        True,
        o["case3_lowest_at_every_alpha"],
        o["case3_lowest_at_every_alpha"],
    )
    add("Fig. 11: case 2 is second", True, o["case2_second_at_every_alpha"], o["case2_second_at_every_alpha"])
    add(
        "Fig. 11: cases 2 and 3 closer together than cases 2 and 1",
        True,
        o["cases_2_3_closer_than_2_1"],
        o["cases_2_3_closer_than_2_1"],
    )
    # the design's workspace and condition map: the paper's checks for its design,
    # findings (no printed number to compare with) for another design
    w = rep["workspace"]
    ok = abs(w["formula_error"]) <= w["grid_error_bound"]
    note = (
        f"difference {w['formula_error']:.2e} m² {'within' if ok else 'beyond'} the grid's error "
        f"{w['grid_error_bound']:.2e} m²"
    )
    if paper:
        add(
            "W_op = W_o + l_t * delta_rho3 (m²)",
            round(w["formula_area"], 4),
            round(w["area_Wop"], 4),
            ok,
            note,
            scope="design",
        )
    else:
        find(
            "the paper's relation area(W_op) = area(W_o) + l_t Δρ3 (m²)",
            round(w["formula_area"], 4),
            round(w["area_Wop"], 4),
            ok,
            note + "; the paper states it for its design: it needs every line "
            "parallel to the table axis to cross W_o in one piece, and W_o's widest chord across the axis to be l_t",
        )
    seg = rep["condition_maps"]["isotropic_segment"]
    if abs(design.gamma1 - math.pi / 4) > 1e-12:
        not_applicable.append(
            {
                "quantity": "Orthoglide's isotropic continuum (kappa_o = 1 on a straight segment at 45° in x0-y0)",
                "why": f"it needs gamma1 = 45° (perpendicular slider axes); this design has gamma1 = "
                f"{design.gamma1_deg:.6g}°",
            }
        )
    elif seg is None:
        (add if paper else find)(
            "Orthoglide's isotropic continuum: kappa_o = 1 on a straight segment", "a segment", "not found", False
        )
    else:
        ang = seg["angle_deg"]
        want = (design.theta1_deg - 90.0 + 90.0) % 180.0 - 90.0  # across the table axis, in [-90, 90)
        agree = abs((ang - want + 90.0) % 180.0 - 90.0) < 1e-6 and seg["max_offset"] < 1e-9
        if paper:
            add(
                "Orthoglide's isotropic continuum: kappa_o = 1 on a straight segment at 45° in x0-y0",
                "45° segment",
                f"{ang:.4f}° (i.e. {abs(ang):.1f}°, across the table axis), length {seg['length']:.3f} m",
                agree,
                scope="design",
            )
        else:
            find(
                "kappa_o = 1 on a straight segment across the table axis (the paper's 45° segment is at "
                "theta1 − 90° in x0-y0)",
                f"{want:.4f}°",
                f"{ang:.4f}°, length {seg['length']:.3f} m",
                agree,
            )
    if not paper:
        not_applicable.append(
            {
                "quantity": "the paper's workspace (Fig. 4) and its W_op formula check, as printed",
                "why": "they are for the paper's design: for this design the workspace and condition maps are "
                "reported as findings, with nothing printed to compare them with",
            }
        )
    return out, findings, not_applicable


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def _markdown(rep: dict) -> str:
    d = rep["design"]
    paper = d["is_paper_design"]
    lim = d["rho_limits"]
    if paper:
        L = [
            "# Reproduction of Moreno & Pámanes (2011)",
            "",
            (
                "Every number the paper prints, recomputed by pkm-kinematics (closed form, eqs. 11–18, and the generic "
                "Pinocchio closed-loop Jacobian), for the paper's design."
            ),
            "",
        ]
    else:
        L = [
            f"# Design study: {d['name']}",
            "",
            (
                "The analyses of Moreno & Pámanes (2011), recomputed by pkm-kinematics for a design that is **not** "
                "the paper's. The workspaces (Fig. 4) and the condition maps are this design's. The three cases, the "
                "isotropic designs (Fig. 6) and the velocity-error study (Fig. 11) are the paper's own and do not "
                "depend on the design studied: only they, and the general relations below, are compared with the paper."
            ),
            "",
        ]
    L += [
        "## Design",
        "",
        "| parameter | value |",
        "|---|---|",
        f"| name | {d['name']}{' (preset ' + repr(d['preset']) + ')' if d['preset'] else ''} |",
        f"| γ1, half the angle between the slider axes | {_fmt(d['gamma1_deg'])}° |",
        f"| θ1, direction of the table axis from x0 | {_fmt(d['theta1_deg'])}° |",
        f"| L, link length | {_fmt(d['length'])} m |",
        f"| ρ1 limits | [{_fmt(lim[0][0])}, {_fmt(lim[0][1])}] m |",
        f"| ρ2 limits | [{_fmt(lim[1][0])}, {_fmt(lim[1][1])}] m |",
        f"| ρ3 (table) limits | [{_fmt(lim[2][0])}, {_fmt(lim[2][1])}] m |",
        "",
    ]
    L += [
        "## Checks against the paper",
        "",
        (
            "Scope *paper's cases*: computed on the paper's own cases and designs, valid whatever design is studied; "
            "scope *design*: computed on the design above."
        ),
        "",
        "| quantity | paper | computed | agree | scope | note |",
        "|---|---|---|---|---|---|",
    ]
    for c in rep["paper_checks"]:
        L.append(
            f"| {c['quantity']} | {_fmt(c['paper'])} | {_fmt(c['computed'])} | "
            f"{'yes' if c['agree'] else '**no**'} | {c['scope']} | {c['note']} |"
        )
    if rep["paper_checks_not_applicable"]:
        L += ["", "The paper's checks that do not apply to this design:", ""]
        L += [f"- {c['quantity']}: {c['why']}." for c in rep["paper_checks_not_applicable"]]
    if rep["design_findings"]:
        L += [
            "",
            "## Findings for this design",
            "",
            (
                "Relations the paper states for its own design, evaluated on "
                "this one (nothing printed to compare with; a relation that does not hold is not a failed check)."
            ),
            "",
            "| relation | expected | computed | holds | note |",
            "|---|---|---|---|---|",
        ]
        for c in rep["design_findings"]:
            L.append(
                f"| {c['quantity']} | {_fmt(c['expected'])} | {_fmt(c['computed'])} | "
                f"{'yes' if c['holds'] else 'no'} | {c['note']} |"
            )
    L += [
        "",
        "## Cases",
        "",
        "| case | γ1, γ2, γ3 (deg) | ρ (m) | J_op | κ_op | κ_o | generic − closed form |",
        "|---|---|---|---|---|---|---|",
    ]
    for k, c in rep["cases"].items():
        L.append(
            f"| {k} | {_fmt([round(x, 4) for x in c['gamma_deg']])} | {_fmt([round(x, 4) for x in c['rho']])} | "
            f"{_fmt(np.round(c['J_op'], 4).tolist())} | {c['kappa_op']:.4f} | {c['kappa_o']:.4f} | "
            f"{c['generic_minus_closed_form_max']:.1e} |"
        )
    w = rep["workspace"]
    L += [
        "",
        "## Workspace" + ("" if paper else f" of {d['name']}"),
        "",
        f"- area(W_o) = {w['area_Wo']:.4f} m² (grid), {w['area_Wo_by_jacobian_integral']:.4f} m² "
        "(integral of |det J_o| over the sliders)",
        f"- area(W_op) = {w['area_Wop']:.4f} m², l_t = {w['l_t']:.4f} m, Δρ3 = {w['delta_rho3']:.4f} m",
        f"- area(W_o) + l_t Δρ3 = {w['formula_area']:.4f} m² (difference {w['formula_error']:.2e} m², "
        f"grid error ≤ {w['grid_error_bound']:.2e} m²)",
        "",
        "## Velocity-error study (Fig. 11)",
        "",
        "| case | ε_x min (m/s) | ε_x max (m/s) | ratio min | ratio max |",
        "|---|---|---|---|---|",
    ]
    for k in ("1", "2", "3"):
        s = rep["error_study"][k]
        L.append(
            f"| {k} | {s['abs_error_min']:.4f} | {s['abs_error_max']:.4f} | "
            f"{s['ratio_min']:.4f} | {s['ratio_max']:.4f} |"
        )
    L += ["", "ε_x does not depend on α: x_e − x_r = J ρ̇_p because J J⁺ = I.", "", "## Figures", ""]
    for f in rep["figures"]:
        L += [f"- [{f['file']}]({f['file']}): {f['shows']}; {f['design']}"]
    L += [""]
    for f in rep["figures"]:
        L += [f"![{f['shows']}]({f['file']})", ""]
    L += [
        (
            f"All {len(rep['paper_checks'])} applicable checks agree: {'yes' if rep['all_agree'] else 'no'}. "
            f"Run time {rep.get('seconds', 0):.1f} s."
        ),
        "",
    ]
    return "\n".join(L)
