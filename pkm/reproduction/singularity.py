"""Singularities of the paper's machine (docs/model.md section 4).

- Parallel (type 2, A_op singular): links AC and BC parallel,
  sin(gamma2 + gamma3) = 0; C can move with the actuators locked.
- Serial (type 1, B_op loses rank in the PKM's columns): a link perpendicular
  to its slider, cos(gamma1 - gamma3) = 0 (leg AC) or cos(gamma1 - gamma2) = 0
  (leg BC). The PKM alone then moves C along one direction only (J_o has
  rank 1); with the table J_op keeps rank 2, the table column (-r3) supplying
  the lost direction, so kappa_o = inf while kappa_op stays finite.

Angles in rad; distances are the dimensionless measures above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkm.paper.analytic import gammas
from pkm.paper.batch import bounding_box
from pkm.paper.design import Design

__all__ = ["SingularityInfo", "classify", "distances", "loci"]

#: Distances below this count as singular in :func:`classify`.
DEFAULT_TOL = 1e-9


def distances(gamma1, gamma2, gamma3) -> dict:
    """Distance measures to each singularity: ``parallel`` = |sin(g2 + g3)|,
    ``serial_AC`` = |cos(g1 - g3)|, ``serial_BC`` = |cos(g1 - g2)|."""
    g1, g2, g3 = (np.asarray(g, float) for g in (gamma1, gamma2, gamma3))
    return {
        "parallel": np.abs(np.sin(g2 + g3)),
        "serial_AC": np.abs(np.cos(g1 - g3)),
        "serial_BC": np.abs(np.cos(g1 - g2)),
    }


@dataclass(frozen=True)
class SingularityInfo:
    """Classification of one configuration.

    Attributes:
        kind: ``"none"``, ``"serial"`` or ``"parallel"`` (parallel wins when both).
        legs: For serial: the legs at their serial singularity (``"AC"``, ``"BC"``).
        distances: The measures of :func:`distances` (floats).
    """

    kind: str
    legs: tuple[str, ...]
    distances: dict


def classify(design: Design, gamma2: float, gamma3: float, tol: float = DEFAULT_TOL) -> SingularityInfo:
    """Classify a configuration given by its pose angles (rad)."""
    d = {k: float(v) for k, v in distances(design.gamma1, gamma2, gamma3).items()}
    legs = tuple(leg for leg in ("AC", "BC") if d[f"serial_{leg}"] <= tol)
    if d["parallel"] <= tol:
        return SingularityInfo("parallel", legs, d)
    if legs:
        return SingularityInfo("serial", legs, d)
    return SingularityInfo("none", (), d)


def loci(design: Design, resolution: int = 400) -> dict:
    """Singularity distance fields over the plane of C (world frame), for contouring.

    For every C within reach of both slider axes (|distance to each axis| <= L),
    the working-mode slider positions (docs/model.md section 2, joint limits ignored)
    give gamma2, gamma3 and the three distance measures; the loci are their
    zero level sets. The serial loci are the lines at distance L from the slider
    axes (the edge of reach), the parallel locus the curves where |AB| = 2L
    (links aligned) or A = B (links coincide, here rho1 = rho2 = 0).

    Returns:
        dict with ``x``, ``y`` (1-D, m), and ``signed_parallel`` = sin(g2 + g3),
        ``serial_AC`` = cos(g1 - g3), ``serial_BC`` = cos(g1 - g2) on the grid
        (nan out of reach).
    """
    from pkm.paper.analytic import inverse_rho

    xmin, xmax, ymin, ymax = bounding_box(design)
    x = np.linspace(xmin, xmax, resolution)
    y = np.linspace(ymin, ymax, resolution)
    C = np.stack(np.meshgrid(x, y), -1)
    rho = inverse_rho(design, C, strict=False)
    g2, g3 = gammas(design, rho[..., 0], rho[..., 1], C)
    g1 = design.gamma1
    return {
        "x": x,
        "y": y,
        "signed_parallel": np.sin(g2 + g3),
        "serial_AC": np.cos(g1 - g3),
        "serial_BC": np.cos(g1 - g2),
    }
