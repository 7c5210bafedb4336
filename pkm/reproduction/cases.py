"""The paper's three cases (docs/model.md section 6), each derived, none typed in.

1. The Orthoglide's isotropic configuration (gamma1 = 45 deg, C at O,
   gamma2 = gamma3 = 45 deg): the Orthoglide alone is isotropic there, the
   assisted PKM is not (kappa_op = sqrt 2).
2. The isotropic configuration of the assisted Orthoglide: the minimum of
   kappa_op over the workspace of the gamma1 = 45 deg design
   (:func:`pkm.reproduction.isotropy.min_kappa_configuration`).
3. The isotropic design (:func:`pkm.reproduction.isotropy.find_isotropic_design`):
   gamma1 = 60 deg, gamma2 = gamma3 = 30 deg.

Each case has rho3 = 0 (J_op does not depend on rho3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from pkm.errors import PkmError
from pkm.paper.analytic import joint_values_from_gammas
from pkm.paper.closed_form import J_o, J_op, kappa
from pkm.paper.design import Design
from pkm.reproduction.isotropy import find_isotropic_design, min_kappa_configuration

__all__ = ["Case", "case", "cases"]


@dataclass(frozen=True)
class Case:
    """One of the paper's cases.

    Attributes:
        number: 1, 2 or 3.
        title: What it is.
        design: Its design (theta1 = 45 deg, L = 1 m, the paper's limits).
        gamma2, gamma3: Pose angles, rad.
        rho: (rho1, rho2, rho3), m.
    """

    number: int
    title: str
    design: Design
    gamma2: float
    gamma3: float
    rho: tuple[float, float, float]

    @property
    def gamma_deg(self) -> list[float]:
        """[gamma1, gamma2, gamma3] in degrees."""
        return [self.design.gamma1_deg, math.degrees(self.gamma2), math.degrees(self.gamma3)]

    @property
    def J_op(self) -> np.ndarray:
        """Closed-form J_op (eq. 13), 2x3."""
        return J_op(self.design.gamma1, self.gamma2, self.gamma3)

    @property
    def kappa_op(self) -> float:
        """Condition number of J_op."""
        return float(kappa(self.J_op))

    @property
    def kappa_o(self) -> float:
        """Condition number of J_o (the Orthoglide alone)."""
        return float(kappa(J_o(self.design.gamma1, self.gamma2, self.gamma3)))


@cache
def _cases() -> tuple[Case, ...]:
    d1 = Design.from_degrees(45.0, 45.0)
    g = math.pi / 4
    r1, r2 = joint_values_from_gammas(d1, g, g)
    c1 = Case(1, "Orthoglide's isotropic configuration (C at O)", d1, g, g, (float(r1), float(r2), 0.0))
    p = min_kappa_configuration(d1)
    c2 = Case(
        2,
        "isotropic configuration of the assisted Orthoglide (minimum kappa_op)",
        d1,
        p.gamma2,
        p.gamma3,
        (p.rho[0], p.rho[1], 0.0),
    )
    d3, g3 = find_isotropic_design(theta1=math.pi / 4)
    r1, r2 = joint_values_from_gammas(d3, g3, g3)
    c3 = Case(3, "isotropic design: slider axes and table axis 120 deg apart", d3, g3, g3, (float(r1), float(r2), 0.0))
    return (c1, c2, c3)


def cases() -> tuple[Case, ...]:
    """The three cases, computed once per process."""
    return _cases()


def case(number) -> Case:
    """Case 1, 2 or 3.

    Raises:
        PkmError: any other number.
    """
    import numbers

    n = 0
    if isinstance(number, numbers.Real) and not isinstance(number, bool) and number in (1, 2, 3):
        n = int(float(number))  # exactly 1, 2 or 3
    if n not in (1, 2, 3):
        shown = repr(number) if len(repr(number)) <= 40 else repr(number)[:37] + "..."
        raise PkmError(f"case must be 1, 2 or 3, got {shown}")
    return _cases()[n - 1]
