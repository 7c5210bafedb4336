"""Design parameters of the paper's machine (2-PRR Orthoglide + table).

Names follow Moreno & Pamanes (2011): ``gamma1`` is half the angle between the
two slider axes, ``theta1`` the direction of the table's motion axis from x0,
``length`` the common link length L = |AC| = |BC|.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace

import numpy as np

from pkm.errors import DesignError

__all__ = ["MAX_ANGLE", "MAX_LENGTH", "MIN_LENGTH", "Design", "PRESETS"]

_DEFAULT_LIMITS = ((0.0, 1.5), (0.0, 1.5), (-1.0, 1.0))


#: Largest |value| accepted for the link length and the slider limits, m (bounds every size
#: derived from a design, and keeps every formatted number finite).
MAX_LENGTH = 1e3
#: Smallest link length accepted, m.
MIN_LENGTH = 1e-6
#: Largest |theta1| accepted, rad (any direction is reachable well within it).
MAX_ANGLE = 100 * math.pi


def _short(v, n: int = 80) -> str:
    r = repr(v)
    return r if len(r) <= n else r[: n - 3] + "..."


def _real(name: str, v) -> float:
    """``v`` as a finite float; DesignError for bool, str, None, complex, arrays of size != 1, nan, inf."""
    if isinstance(v, np.ndarray) and v.ndim == 0 and v.dtype.kind in "iuf":
        v = v.item()
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise DesignError(f"{name} must be a real number, got {_short(v)}")
    try:
        f = float(v)
    except OverflowError:
        raise DesignError(f"{name} is too large, got an integer of {len(str(abs(math.trunc(v))))} digits") from None
    if not math.isfinite(f):
        raise DesignError(f"{name} must be finite, got {f}")
    return f


def _len(x) -> int | None:
    """len(x) for a sequence (not str/bytes/dict/0-d array), else None."""
    if isinstance(x, (str, bytes, dict)):
        return None
    try:
        return len(x)
    except TypeError:
        return None


def _check_limits(name: str, lim) -> tuple[float, float]:
    if _len(lim) != 2:
        raise DesignError(f"{name}: limits must be two numbers (lower, upper) in m, got {_short(lim)}")
    lo, hi = (_real(f"{name} limit", v) for v in lim)
    if max(abs(lo), abs(hi)) > MAX_LENGTH:
        raise DesignError(f"{name}: limits ({lo:.6g}, {hi:.6g}) m exceed the supported |value| <= {MAX_LENGTH:g} m")
    if lo > hi:
        raise DesignError(f"{name}: lower limit {lo} m is above upper limit {hi} m")
    return lo, hi


@dataclass(frozen=True)
class Design:
    """A design of the assisted PKM (immutable).

    Attributes:
        gamma1: Half the angle between the slider axes, rad, in (0, pi/2)
            (paper's gamma1; pi/4 for the Orthoglide).
        theta1: Angle of the table's motion axis from x0, rad (paper's theta1),
            |theta1| <= :data:`MAX_ANGLE`.
        length: Link length L, m, in [:data:`MIN_LENGTH`, :data:`MAX_LENGTH`].
        rho_limits: ((lo, hi) for rho1, rho2, rho3), m, each |value| <= :data:`MAX_LENGTH`.

    Every field must be a finite real number (bool, str, None, complex are refused
    with :class:`~pkm.errors.DesignError`; numpy scalars are accepted).
        table: Whether the translational table (rho3) is present.
    """

    gamma1: float = math.pi / 4
    theta1: float = math.pi / 4
    length: float = 1.0
    rho_limits: tuple = field(default=_DEFAULT_LIMITS)
    table: bool = True

    def __post_init__(self):
        g1, t1, length = (_real(n, getattr(self, n)) for n in ("gamma1", "theta1", "length"))
        if not 0.0 < g1 < math.pi / 2:
            raise DesignError(f"gamma1 = {math.degrees(g1):.6g} deg is outside (0, 90) deg")
        if abs(t1) > MAX_ANGLE:
            raise DesignError(f"theta1 = {t1:.6g} rad is outside the supported |theta1| <= {MAX_ANGLE:.6g} rad")
        if not MIN_LENGTH <= length <= MAX_LENGTH:
            raise DesignError(f"link length L = {length:.6g} m must be in [{MIN_LENGTH:g}, {MAX_LENGTH:g}] m")
        lims = self.rho_limits
        if _len(lims) != 3:
            raise DesignError(
                f"rho_limits needs three (lower, upper) pairs in m (rho1, rho2, rho3), got {_short(lims)}"
            )
        lims = tuple(_check_limits(f"rho{i + 1}", lim) for i, lim in enumerate(lims))
        if not isinstance(self.table, (bool, np.bool_)):
            raise DesignError(f"table must be True or False, got {_short(self.table)}")
        object.__setattr__(self, "gamma1", g1)
        object.__setattr__(self, "theta1", t1)
        object.__setattr__(self, "length", length)
        object.__setattr__(self, "rho_limits", lims)
        object.__setattr__(self, "table", bool(self.table))

    @classmethod
    def from_degrees(
        cls,
        gamma1_deg: float = 45.0,
        theta1_deg: float = 45.0,
        length: float = 1.0,
        rho_limits=_DEFAULT_LIMITS,
        table: bool = True,
    ) -> Design:
        """Build a design from angles in degrees (gamma1_deg, theta1_deg) and L in m.

        Raises:
            DesignError: a value is not a finite real number (str, None, complex,
                nan are refused), or out of range (see :class:`Design`).
        """
        g, t = math.radians(_real("gamma1_deg", gamma1_deg)), math.radians(_real("theta1_deg", theta1_deg))
        if _len(rho_limits) is None:
            raise DesignError(f"rho_limits needs three (lower, upper) pairs in m, got {_short(rho_limits)}")
        return cls(g, t, length, tuple(rho_limits), table)

    @property
    def gamma1_deg(self) -> float:
        """gamma1 in degrees."""
        return math.degrees(self.gamma1)

    @property
    def theta1_deg(self) -> float:
        """theta1 in degrees."""
        return math.degrees(self.theta1)

    def with_(self, **changes) -> Design:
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
    def from_dict(cls, d: dict) -> Design:
        """Inverse of :meth:`as_dict`."""
        try:
            return cls.from_degrees(
                d["gamma1_deg"],
                d["theta1_deg"],
                d["length"],
                tuple(tuple(x) for x in d["rho_limits"]),
                bool(d["table"]),
            )
        except (KeyError, TypeError) as exc:
            raise DesignError(f"malformed design mapping {_short(d)}: {_short(exc)}") from None


#: Named designs: ``orthoglide`` (gamma1 = theta1 = 45 deg) and ``symmetric``
#: (case 3 of the paper: slider and table axes 120 deg apart, gamma1 = 60 deg).
PRESETS = {
    "orthoglide": Design.from_degrees(45.0, 45.0),
    "symmetric": Design.from_degrees(60.0, 45.0),
}
