"""Names of a design in reports and figure titles: the paper's design or another one.

The paper studies one design (gamma1 = theta1 = 45 deg, L = 1 m, slider limits
[0, 1.5] m, table limits [-1, 1] m); ``reproduce`` can study any other. Reports
and figures say which one they show.
"""

from __future__ import annotations

from pkm.paper.design import PRESETS, Design

__all__ = ["PAPER_DESIGN", "design_label", "design_parameters", "is_paper_design"]

#: The design the paper studies (its workspace, condition maps and Fig. 4).
PAPER_DESIGN = Design()


def _num(v: float) -> str:
    """A number written shortly: 45, 1.5, 32.3049 (at most 6 significant digits), never -0."""
    s = f"{v:.6g}"
    return "0" if float(s) == 0 else s


def _same(a: Design, b: Design) -> bool:
    """Equal designs, angles to 1e-12 rad and lengths to 1e-12 m."""
    va = (a.gamma1, a.theta1, a.length, *(v for lim in a.rho_limits for v in lim))
    vb = (b.gamma1, b.theta1, b.length, *(v for lim in b.rho_limits for v in lim))
    return a.table == b.table and all(abs(x - y) <= 1e-12 for x, y in zip(va, vb, strict=True))


def is_paper_design(design: Design) -> bool:
    """True when ``design`` is the paper's (angles to 1e-12 rad, lengths to 1e-12 m)."""
    return _same(design, PAPER_DESIGN)


def design_label(design: Design, limits: bool = True) -> str:
    """Short human name of a design, for titles: "the paper's design" or its parameters.

    Args:
        design: The design.
        limits: Also name the slider and table limits (m) that differ from
            the paper's.

    Returns:
        e.g. ``"γ1 = 50°, θ1 = 30°, L = 1 m"`` (angles in deg, lengths in m).
    """
    if is_paper_design(design):
        return "the paper's design"
    s = f"γ1 = {_num(design.gamma1_deg)}°, θ1 = {_num(design.theta1_deg)}°, L = {_num(design.length)} m"
    if limits:
        for i, (lim, ref) in enumerate(zip(design.rho_limits, PAPER_DESIGN.rho_limits, strict=True)):
            if any(abs(a - b) > 1e-12 for a, b in zip(lim, ref, strict=True)):
                s += f", ρ{i + 1} ∈ [{_num(lim[0])}, {_num(lim[1])}] m"
    if not design.table:
        s += ", no table"
    return s


def design_parameters(design: Design) -> dict:
    """The design as the report names it (plain data; angles in deg, lengths in m).

    The keys of :meth:`Design.as_dict` (``gamma1_deg``, ``theta1_deg``,
    ``length`` in m, ``rho_limits`` [[lo, hi]] in m for rho1, rho2, rho3,
    ``table``; so :meth:`Design.from_dict` reads it back) plus ``name``
    (:func:`design_label`), ``is_paper_design``, ``preset`` (its name in
    :data:`pkm.paper.design.PRESETS`, or None) and ``units``.
    """
    return {
        "name": design_label(design),
        "is_paper_design": is_paper_design(design),
        "preset": next((k for k, v in PRESETS.items() if _same(v, design)), None),
        **design.as_dict(),
        "units": {"gamma1_deg": "deg", "theta1_deg": "deg", "length": "m", "rho_limits": "m"},
    }
