"""Task rows by name and the task as a value: the one vocabulary of the package.

A task row is one component of the twist of a frame relative to a reference frame,
expressed in the reference frame: the linear velocity ``x``, ``y``, ``z`` (m/s) and
the angular velocity ``rx``, ``ry``, ``rz`` (rad/s), in Pinocchio's order (linear
first). A task selects an ordered subset of them:

- by name: ``"x,y,rz"`` (commas or spaces), or a sequence ``("x", "y", "rz")``;
- by alias: ``"xy"`` (x, y), ``"xyz"`` (x, y, z), ``"full"`` (all six).

Every layer (Jacobian, inverse kinematics, analysis, viewer, planner, synthesis)
parses rows with :func:`parse_axes`; nothing else spells out the vocabulary.

Mixed linear and angular rows are dimensionally inhomogeneous (m/s beside rad/s):
a characteristic length ``length`` (m) scales the angular rows (``L * omega``, m/s)
where a condition number is taken (:meth:`Task.scale`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pkm.errors import PkmError
from pkm.util.text import brief

__all__ = ["ALIASES", "AXES", "Task", "axes_name", "axis_indices", "parse_axes"]

#: Task rows by name, in the order of Pinocchio's twist (linear m/s, then angular rad/s).
AXES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
#: Short names of common row sets.
ALIASES: dict[str, tuple[str, ...]] = {
    "xy": ("x", "y"),
    "xyz": ("x", "y", "z"),
    "full": AXES,
}
_INDEX = {a: i for i, a in enumerate(AXES)}


def parse_axes(rows: str | Sequence[str]) -> tuple[str, ...]:
    """Task rows from a name, an alias or a sequence of names.

    Args:
        rows: ``"xy"``, ``"xyz"``, ``"full"``, ``"x,y,rz"`` (commas and/or spaces,
            any case) or a sequence of names from :data:`AXES`.

    Returns:
        The ordered, non-empty tuple of row names, without repeats.

    Raises:
        PkmError: an empty selection, an unknown or repeated name, a value that is
            neither a string nor a sequence of strings.
    """
    if isinstance(rows, str):
        key = rows.strip().lower()
        if key in ALIASES:
            return ALIASES[key]
        names = [p for p in key.replace(",", " ").split() if p]
    elif isinstance(rows, Sequence) and all(isinstance(r, str) for r in rows):
        names = [r.strip().lower() for r in rows]
    else:
        raise PkmError(f"rows must be a string such as 'x,y,rz' or a sequence of row names, got {brief(rows)}")
    if not names:
        raise PkmError(f"rows must name at least one of {', '.join(AXES)} (or xy, xyz, full), got {brief(rows)}")
    bad = [n for n in names if n not in _INDEX]
    if bad:
        raise PkmError(
            f"unknown task row(s) {', '.join(map(repr, bad))} in {brief(rows)}: rows are {', '.join(AXES)} "
            "(or the aliases xy, xyz, full)"
        )
    if len(set(names)) != len(names):
        raise PkmError(f"task rows repeat a name in {brief(rows)}")
    return tuple(names)


def axis_indices(rows: str | Sequence[str]) -> tuple[int, ...]:
    """Indices of the rows in the 6-vector twist (0..2 linear, 3..5 angular)."""
    return tuple(_INDEX[a] for a in parse_axes(rows))


def axes_name(axes: Sequence[str]) -> str:
    """The canonical spelling of a row set: its alias where one exists, else ``"x,y,rz"``."""
    t = tuple(axes)
    for k, v in ALIASES.items():
        if v == t:
            return k
    return ",".join(t)


@dataclass(frozen=True)
class Task:
    """What a Jacobian, an inverse kinematics or an analysis is about.

    Attributes:
        frame: Name of the moving (effector) frame.
        reference: Name of the frame the motion is measured in (``"world"`` for
            the world frame).
        axes: Ordered task rows (see :data:`AXES`); any spelling accepted by
            :func:`parse_axes` is normalised at construction.
        length: Characteristic length (m) scaling the angular rows where a
            condition number is taken, or None (rows used as they are).
    """

    frame: str
    reference: str = "world"
    axes: tuple[str, ...] = ALIASES["xy"]
    length: float | None = None

    def __post_init__(self) -> None:
        for name in ("frame", "reference"):
            v = getattr(self, name)
            if not isinstance(v, str) or not v:
                raise PkmError(f"task {name} must be a non-empty frame name, got {brief(v)}")
        object.__setattr__(self, "axes", parse_axes(self.axes))
        L = self.length
        if L is not None:
            if isinstance(L, bool) or not isinstance(L, (int, float)) or not math.isfinite(L) or L <= 0:
                raise PkmError(f"characteristic length must be a finite number > 0 (m), got {brief(L)}")
            object.__setattr__(self, "length", float(L))

    @property
    def indices(self) -> tuple[int, ...]:
        """Indices of the task rows in the 6-vector twist."""
        return tuple(_INDEX[a] for a in self.axes)

    @property
    def rows(self) -> str:
        """The canonical spelling of the rows (``"xy"``, ``"x,y,rz"``, ...)."""
        return axes_name(self.axes)

    @property
    def linear(self) -> tuple[str, ...]:
        """The translational rows (m)."""
        return tuple(a for a in self.axes if not a.startswith("r"))

    @property
    def angular(self) -> tuple[str, ...]:
        """The rotational rows (rad)."""
        return tuple(a for a in self.axes if a.startswith("r"))

    def scale(self, J: np.ndarray) -> np.ndarray:
        """``J`` (task rows on axis -2: ``(n, m)`` or a batch ``(N, n, m)``) with its
        angular rows times ``length`` (rad/s -> m/s).

        Returns ``J`` itself when no length is set or no row is angular.
        """
        if self.length is None or not self.angular:
            return J
        s = np.array([self.length if a.startswith("r") else 1.0 for a in self.axes])
        return J * s[:, None]
