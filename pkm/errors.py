"""Exceptions raised by pkm-kinematics.

Every error the package raises on bad input is a subclass of :class:`PkmError`,
itself a :class:`ValueError`, so ``except ValueError`` keeps working for callers
that do not know this package. A call that raises changes nothing: loaded robots
are immutable and no partial result is returned.
"""

from __future__ import annotations

__all__ = [
    "ClosureSpecError",
    "DesignError",
    "JointLimitError",
    "PkmError",
    "PkmWarning",
    "SingularityError",
    "UnreachableError",
]


class PkmError(ValueError):
    """Base class of every error raised by pkm-kinematics on bad input."""


class JointLimitError(PkmError):
    """An actuated value lies outside its joint limits.

    Attributes:
        joint: Name of the joint.
        value: The offending value (m or rad).
        lower: Lower limit (m or rad).
        upper: Upper limit (m or rad).
    """

    def __init__(self, joint: str, value: float, lower: float, upper: float):
        self.joint, self.value, self.lower, self.upper = joint, value, lower, upper
        super().__init__(f"joint '{joint}': value {value:.6g} is outside its limits [{lower:.6g}, {upper:.6g}]")


class UnreachableError(PkmError):
    """The loop cannot close, or a pose lies outside the workspace."""


class SingularityError(PkmError):
    """A quantity that does not exist at a singularity was asked for.

    Attributes:
        kind: ``"parallel"`` (type 2: the passive joints can move with the
            actuators locked) or ``"serial"`` (type 1).
        distance: The distance measure to the singularity at the query point
            (for the paper's machine ``|sin(gamma2 + gamma3)|``).
    """

    def __init__(self, kind: str, message: str, distance: float | None = None):
        self.kind = kind
        self.distance = distance
        super().__init__(f"{kind} singularity: {message}")


class ClosureSpecError(PkmError):
    """A closure sidecar or a URDF is malformed or names unknown frames/joints."""


class DesignError(PkmError):
    """Design parameters are invalid (e.g. gamma1 outside (0, 90) deg, L <= 0)."""


class PkmWarning(UserWarning):
    """A warning about an input that was accepted but is probably not what was meant, or
    accepted with a change: a URDF with closure frames and no sidecar, a conversion naming
    an unknown joint, idle motions resolved by minimum norm, Z words ignored by the planar
    planner."""
