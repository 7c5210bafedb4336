"""Task regions: where every accepted design must work, as points checked at a stated resolution.

Coordinates are those of the task frame in the task's reference frame (m): two for
rows ``xy``, three otherwise (a 2-D region in a 3-D task lies at z = 0 unless given).

- ``point X Y [Z]``: one point;
- ``box X0 Y0 X1 Y1`` (or ``X0 Y0 Z0 X1 Y1 Z1``): a cell-centred grid of step
  ``resolution`` plus the corners and edge midpoints (the extremes of a box are
  where reach fails first);
- ``disk X Y R``: the centre, rings every ``resolution`` and the rim, each ring
  sampled every ``resolution`` of arc;
- a file: one point per line, numbers separated by spaces or commas (``#`` comments).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pkm.errors import PkmError
from pkm.util.text import brief

__all__ = ["MAX_POINTS", "Region", "parse_region"]

#: Most region points one design is checked at.
MAX_POINTS = 20_000


@dataclass(frozen=True)
class Region:
    """A task region.

    Attributes:
        kind: ``"point"``, ``"box"``, ``"disk"`` or ``"points"`` (a file).
        values: The numbers that define it (m).
        resolution: Spacing of the checked points (m).
        points: ``(N, d)`` checked points (m).
    """

    kind: str
    values: tuple[float, ...]
    resolution: float
    points: np.ndarray

    @property
    def dim(self) -> int:
        return int(self.points.shape[1])

    def as_dict(self) -> dict:
        return {
            "kind": self.kind,
            "values": list(self.values),
            "resolution_m": self.resolution,
            "points": int(self.points.shape[0]),
        }

    def for_dim(self, d: int) -> np.ndarray:
        """The points with ``d`` coordinates (a 2-D region padded with z = 0 for a 3-D task)."""
        P = self.points
        if P.shape[1] == d:
            return P
        if P.shape[1] == 2 and d == 3:
            return np.column_stack([P, np.zeros(len(P))])
        raise PkmError(f"a {P.shape[1]}-D region for a task of {d} position rows")


def _numbers(tokens, what: str) -> tuple[float, ...]:
    out = []
    for t in tokens:
        try:
            v = float(t)
        except (TypeError, ValueError):
            raise PkmError(f"{what}: {brief(t)} is not a number (m)") from None
        if not math.isfinite(v):
            raise PkmError(f"{what}: {brief(t)} is not finite")
        out.append(v)
    return tuple(out)


def _limit(P: np.ndarray, what: str) -> np.ndarray:
    if P.shape[0] > MAX_POINTS:
        raise PkmError(f"{what} has {P.shape[0]} points at this resolution, more than {MAX_POINTS}; use a coarser one")
    return P


def _axis(lo: float, hi: float, h: float) -> np.ndarray:
    n = max(1, math.ceil((hi - lo) / h - 1e-9))
    return lo + (hi - lo) * (np.arange(n) + 0.5) / n


def _box(v: tuple[float, ...], h: float) -> np.ndarray:
    d = len(v) // 2
    lo, hi = np.array(v[:d]), np.array(v[d:])
    if np.any(hi <= lo):
        raise PkmError(f"box: the second corner must be above the first on every axis, got {list(v)}")
    if math.prod(math.ceil((b - a) / h) for a, b in zip(lo, hi, strict=True)) > MAX_POINTS:
        raise PkmError(f"box at resolution {h:g} m has more than {MAX_POINTS} points; use a coarser one")
    inner = np.stack([m.ravel() for m in np.meshgrid(*(_axis(a, b, h) for a, b in zip(lo, hi, strict=True)))], -1)
    rim = np.array(np.meshgrid(*([a, (a + b) / 2, b] for a, b in zip(lo, hi, strict=True)))).reshape(d, -1).T
    return np.unique(np.vstack([rim, inner]).round(12), axis=0)


def _disk(x: float, y: float, r: float, h: float) -> np.ndarray:
    if not r > 0:
        raise PkmError(f"disk: the radius must be > 0 m, got {r:g}")
    pts = [(x, y)]
    n_rings = max(1, math.ceil(r / h - 1e-9))
    for k in range(1, n_rings + 1):
        rho = r * k / n_rings
        m = max(6, math.ceil(2 * math.pi * rho / h))
        a = 2 * math.pi * np.arange(m) / m
        pts += list(zip(x + rho * np.cos(a), y + rho * np.sin(a), strict=True))
        if len(pts) > MAX_POINTS:
            raise PkmError(f"disk at resolution {h:g} m has more than {MAX_POINTS} points; use a coarser one")
    return np.array(pts)


def _read_points(path: Path) -> np.ndarray:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PkmError(f"cannot read the region file {brief(str(path), 200)}: {exc}") from None
    rows: list[tuple[float, ...]] = []
    for i, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].replace(",", " ").strip()
        if not line:
            continue
        vals = _numbers(line.split(), f"{path.name} line {i}")
        if len(vals) not in (2, 3) or (rows and len(vals) != len(rows[0])):
            raise PkmError(f"{path.name} line {i}: expected 2 or 3 coordinates (m) like the other lines")
        rows.append(vals)
        if len(rows) > MAX_POINTS:
            raise PkmError(f"{path.name} has more than {MAX_POINTS} points")
    if not rows:
        raise PkmError(f"{path.name}: no points")
    return np.array(rows, float)


def parse_region(spec, resolution: float | None = None) -> Region:
    """A region from its CLI words (``["disk", "0", "0.9", "0.2"]``) or a file path.

    Args:
        spec: The words after ``--region``, or one path (a str or PathLike).
        resolution: Spacing of the checked points (m); default a tenth of the
            region's largest extent.

    Raises:
        PkmError: an unknown kind, the wrong count of numbers, a non-positive
            resolution or radius, or too many points (named).
    """
    if isinstance(spec, (str, os.PathLike)):
        spec = [os.fspath(spec)]
    words = [str(w) for w in spec]
    if not words:
        raise PkmError("--region needs a kind (point, box, disk) and its numbers, or a file of points")
    kind, rest = words[0].lower(), words[1:]
    if resolution is not None and (not math.isfinite(resolution) or resolution <= 0):
        raise PkmError(f"the region resolution must be > 0 m, got {resolution:g}")
    if kind == "point":
        v = _numbers(rest, "point")
        if len(v) not in (2, 3):
            raise PkmError(f"point takes X Y [Z] (m), got {len(v)} numbers")
        return Region("point", v, resolution or 0.0, np.array([v]))
    if kind == "box":
        v = _numbers(rest, "box")
        if len(v) not in (4, 6):
            raise PkmError(f"box takes X0 Y0 X1 Y1 (or X0 Y0 Z0 X1 Y1 Z1), m; got {len(v)} numbers")
        d = len(v) // 2
        h = resolution or max(b - a for a, b in zip(v[:d], v[d:], strict=True)) / 10
        return Region("box", v, h, _box(v, h))
    if kind == "disk":
        v = _numbers(rest, "disk")
        if len(v) != 3:
            raise PkmError(f"disk takes X Y R (m), got {len(v)} numbers")
        h = resolution or 2 * v[2] / 10
        return Region("disk", v, h, _disk(*v, h))
    if len(words) == 1:
        p = Path(words[0])
        if p.is_file():
            P = _limit(_read_points(p), p.name)
            return Region("points", (), resolution or 0.0, P)
        raise PkmError(f"--region {brief(words[0])}: neither point, box, disk nor a file of points")
    raise PkmError(f"unknown region kind {brief(kind)}: point X Y [Z], box X0 Y0 X1 Y1, disk X Y R, or a file")
