"""Design parameters of the paper's machine (2-PRR Orthoglide + table).

Names follow Moreno & Pamanes (2011): ``gamma1`` is half the angle between the
two slider axes, ``theta1`` the direction of the table's motion axis from x0,
``length`` the common link length L = |AC| = |BC|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from pkm.errors import DesignError

__all__ = ["Design", "PRESETS"]

_DEFAULT_LIMITS = ((0.0, 1.5), (0.0, 1.5), (-1.0, 1.0))


def _check_limits(name: str, lim) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in lim)
    except (TypeError, ValueError):
        raise DesignError(f"{name}: limits must be two numbers (lower, upper), got {lim!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise DesignError(f"{name}: limits must be finite, got ({lo}, {hi})")
    if lo > hi:
        raise DesignError(f"{name}: lower limit {lo} m is above upper limit {hi} m")
    return lo, hi


@dataclass(frozen=True)
class Design:
    """A design of the assisted PKM (immutable).

    Attributes:
        gamma1: Half the angle between the slider axes, rad, in (0, pi/2)
            (paper's gamma1; pi/4 for the Orthoglide).
        theta1: Angle of the table's motion axis from x0, rad (paper's theta1).
        length: Link length L, m (> 0).
        rho_limits: ((lo, hi) for rho1, rho2, rho3), m.
        table: Whether the translational table (rho3) is present.
    """

    gamma1: float = math.pi / 4
    theta1: float = math.pi / 4
    length: float = 1.0
    rho_limits: tuple = field(default=_DEFAULT_LIMITS)
    table: bool = True

    def __post_init__(self):
        for name in ("gamma1", "theta1", "length"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise DesignError(f"{name} must be a finite number, got {v!r}")
        if not 0.0 < self.gamma1 < math.pi / 2:
            raise DesignError(
                f"gamma1 = {math.degrees(self.gamma1):.6g} deg is outside (0, 90) deg"
            )
        if self.length <= 0:
            raise DesignError(f"link length L = {self.length} m must be > 0")
        if len(self.rho_limits) != 3:
            raise DesignError("rho_limits needs three (lower, upper) pairs: rho1, rho2, rho3")
        lims = tuple(_check_limits(f"rho{i + 1}", lim) for i, lim in enumerate(self.rho_limits))
        object.__setattr__(self, "gamma1", float(self.gamma1))
        object.__setattr__(self, "theta1", float(self.theta1))
        object.__setattr__(self, "length", float(self.length))
        object.__setattr__(self, "rho_limits", lims)

    @classmethod
    def from_degrees(
        cls,
        gamma1_deg: float = 45.0,
        theta1_deg: float = 45.0,
        length: float = 1.0,
        rho_limits=_DEFAULT_LIMITS,
        table: bool = True,
    ) -> "Design":
        """Build a design from angles in degrees (gamma1_deg, theta1_deg) and L in m."""
        try:
            g, t = math.radians(float(gamma1_deg)), math.radians(float(theta1_deg))
        except (TypeError, ValueError):
            raise DesignError(
                f"design angles must be numbers, got gamma1={gamma1_deg!r}, theta1={theta1_deg!r}"
            ) from None
        return cls(g, t, length, tuple(rho_limits), table)

    @property
    def gamma1_deg(self) -> float:
        """gamma1 in degrees."""
        return math.degrees(self.gamma1)

    @property
    def theta1_deg(self) -> float:
        """theta1 in degrees."""
        return math.degrees(self.theta1)

    def with_(self, **changes) -> "Design":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def as_dict(self) -> dict:
        """Plain-data form (degrees and metres), as stored in closure sidecars."""
        return {
            "gamma1_deg": round(self.gamma1_deg, 12),
            "theta1_deg": round(self.theta1_deg, 12),
            "length": self.length,
            "rho_limits": [list(lim) for lim in self.rho_limits],
            "table": self.table,
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Design":
        """Inverse of :meth:`as_dict`."""
        try:
            return cls.from_degrees(
                d["gamma1_deg"], d["theta1_deg"], d["length"],
                tuple(tuple(x) for x in d["rho_limits"]), bool(d["table"]),
            )
        except (KeyError, TypeError) as exc:
            raise DesignError(f"malformed design mapping {d!r}: {exc}") from None


#: Named designs: ``orthoglide`` (gamma1 = theta1 = 45 deg) and ``symmetric``
#: (case 3 of the paper: slider and table axes 120 deg apart, gamma1 = 60 deg).
PRESETS = {
    "orthoglide": Design.from_degrees(45.0, 45.0),
    "symmetric": Design.from_degrees(60.0, 45.0),
}
