"""Tool paths on the workpiece (table frame T of PAPER.md section 2), and a planar G-code reader.

A :class:`ToolPath` is a list of line and arc segments in table coordinates
(m), each with its own feed (m/s) or the planner's. Build one from a polyline,
from line/arc/circle primitives (:func:`from_description`), or from G-code
(:func:`parse_gcode`): G0, G1, G2, G3 with I/J or R, F, G90/G91, G20/G21
(millimetres by default), G17, M2/M30, N line numbers, comments in
parentheses or after ``;``. Any other word is an error naming its line.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from pkm.errors import PkmError

__all__ = ["Segment", "ToolPath", "from_description", "parse_gcode"]


@dataclass(frozen=True)
class Segment:
    """A line or a circular arc in the table plane.

    Attributes:
        kind: ``"line"`` or ``"arc"``.
        start, end: End points (m).
        center: Arc centre (m), None for lines.
        ccw: Arc direction (counter-clockwise when True).
        feed: Feed for this segment (m/s), None for the planner's default.
        rapid: A G0 move.
        line_no: Source line (G-code), 0 otherwise.
    """

    kind: str
    start: tuple
    end: tuple
    center: tuple | None = None
    ccw: bool = True
    feed: float | None = None
    rapid: bool = False
    line_no: int = 0

    def _angles(self):
        cx, cy = self.center
        a0 = math.atan2(self.start[1] - cy, self.start[0] - cx)
        a1 = math.atan2(self.end[1] - cy, self.end[0] - cx)
        r = math.hypot(self.start[0] - cx, self.start[1] - cy)
        sweep = (a1 - a0) % (2 * math.pi) if self.ccw else -((a0 - a1) % (2 * math.pi))
        if abs(sweep) < 1e-12 and math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]) < 1e-12:
            sweep = 2 * math.pi if self.ccw else -2 * math.pi  # full circle
        return a0, sweep, r

    @property
    def length(self) -> float:
        """Length (m)."""
        if self.kind == "line":
            return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])
        _, sweep, r = self._angles()
        return abs(sweep) * r

    def at(self, s: np.ndarray) -> np.ndarray:
        """Points (n, 2) at arc lengths s (m) from the start."""
        s = np.asarray(s, float)
        L = self.length
        u = s / L if L > 0 else np.zeros_like(s)
        if self.kind == "line":
            p0, p1 = np.array(self.start), np.array(self.end)
            return p0 + u[:, None] * (p1 - p0)
        a0, sweep, r = self._angles()
        a = a0 + u * sweep
        return np.stack([self.center[0] + r * np.cos(a), self.center[1] + r * np.sin(a)], -1)


@dataclass(frozen=True)
class ToolPath:
    """Segments in table coordinates (m)."""

    segments: tuple

    @property
    def length(self) -> float:
        """Total length (m)."""
        return float(sum(s.length for s in self.segments))

    def sample(self, feed: float, dt: float, rapid: float | None = None):
        """Sample the path in time at its feeds.

        Args:
            feed: Default feed (m/s) for segments without their own.
            dt: Time step (s).
            rapid: Speed of G0 moves (m/s); default 5 x feed.

        Returns:
            (t, points): times (s) from 0, and points (n, 2) on the path, m; the
            last sample is the path's end.
        """
        if not (feed > 0 and math.isfinite(feed)):
            raise PkmError(f"feed must be a positive speed in m/s, got {feed!r}")
        if not (dt > 0 and math.isfinite(dt)):
            raise PkmError(f"dt must be a positive time in s, got {dt!r}")
        rapid = rapid or 5 * feed
        segs = [s for s in self.segments if s.length > 0]
        if not segs:
            raise PkmError("the tool path is empty")
        speeds = [rapid if s.rapid else (s.feed or feed) for s in segs]
        durations = [s.length / v for s, v in zip(segs, speeds)]
        T = float(sum(durations))
        t = np.arange(0.0, T, dt)
        if T - t[-1] > 1e-12:
            t = np.append(t, T)
        out = np.empty((t.size, 2))
        t0 = 0.0
        for s, v, d in zip(segs, speeds, durations):
            m = (t >= t0 - 1e-12) & (t <= t0 + d + 1e-12)
            out[m] = s.at(np.clip((t[m] - t0) * v, 0.0, s.length))
            t0 += d
        return t, out


def _pt(v, what) -> tuple:
    try:
        x, y = (float(c) for c in v)
    except (TypeError, ValueError):
        raise PkmError(f"{what} must be a point [x, y] in m, got {v!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise PkmError(f"{what} must be finite, got {v!r}")
    return (x, y)


def from_description(desc) -> ToolPath:
    """A path from plain data (m, rad, m/s).

    Forms: ``{"polyline": [[x, y], ...]}`` or ``{"segments": [...]}`` with items
    ``{"line": [[x0, y0], [x1, y1]]}``,
    ``{"arc": {"center": [x, y], "radius": r, "start": a0, "end": a1, "ccw": true}}`` and
    ``{"circle": {"center": [x, y], "radius": r, "start": a0}}``; an optional
    ``"feed"`` (m/s) per item or at the top.
    """
    if isinstance(desc, (list, tuple)):
        desc = {"polyline": desc}
    if not isinstance(desc, dict):
        raise PkmError(f"a path description must be a mapping, got {type(desc).__name__}")
    feed = desc.get("feed")
    segs = []
    if "polyline" in desc:
        pts = [_pt(p, f"polyline[{i}]") for i, p in enumerate(desc["polyline"])]
        if len(pts) < 2:
            raise PkmError("a polyline needs at least two points")
        segs = [Segment("line", a, b, feed=feed) for a, b in zip(pts, pts[1:])]
    elif "segments" in desc:
        for i, item in enumerate(desc["segments"]):
            if not isinstance(item, dict) or len(set(item) - {"feed"}) != 1:
                raise PkmError(f"segments[{i}] must have one of 'line', 'arc', 'circle'")
            f = item.get("feed", feed)
            kind = next(k for k in item if k != "feed")
            if kind == "line":
                a, b = item["line"]
                segs.append(Segment("line", _pt(a, f"segments[{i}].line[0]"), _pt(b, f"segments[{i}].line[1]"), feed=f))
            elif kind in ("arc", "circle"):
                a = item[kind]
                try:
                    c = _pt(a["center"], f"segments[{i}].center")
                    r = float(a["radius"])
                    a0 = float(a.get("start", 0.0))
                    a1 = float(a["end"]) if kind == "arc" else a0
                except (KeyError, TypeError, ValueError) as exc:
                    raise PkmError(f"segments[{i}].{kind}: {exc}") from None
                if not r > 0:
                    raise PkmError(f"segments[{i}].{kind}: radius must be > 0 m")
                p0 = (c[0] + r * math.cos(a0), c[1] + r * math.sin(a0))
                p1 = (c[0] + r * math.cos(a1), c[1] + r * math.sin(a1))
                segs.append(Segment("arc", p0, p1, c, bool(a.get("ccw", True)), feed=f))
            else:
                raise PkmError(f"segments[{i}]: unknown kind '{kind}' (line, arc, circle)")
    else:
        raise PkmError("a path description needs 'polyline' or 'segments'")
    return ToolPath(tuple(segs))


_WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")
_SUPPORTED_G = {0, 1, 2, 3, 17, 20, 21, 90, 91}


def parse_gcode(text: str, start=(0.0, 0.0)) -> ToolPath:
    """Parse the planar G-code subset into a :class:`ToolPath` (table frame, m).

    Args:
        text: The program.
        start: Tool position before the first move (m, table frame).

    Raises:
        PkmError: an unsupported or malformed word, naming the line.
    """
    unit, absolute, mode, feed = 1e-3, True, None, None
    x, y = start
    segs = []
    for no, raw in enumerate(text.splitlines(), 1):
        line = re.sub(r"\([^)]*\)", " ", raw).split(";", 1)[0].strip()
        if "(" in line or ")" in line:
            raise PkmError(f"line {no}: unbalanced parenthesis in '{raw.strip()}'")
        if not line or line == "%":
            continue
        pos = 0
        words = []
        for m in _WORD.finditer(line):
            if line[pos:m.start()].strip():
                raise PkmError(f"line {no}: cannot read '{line[pos:m.start()].strip()}' in '{raw.strip()}'")
            words.append((m.group(1).upper(), float(m.group(2))))
            pos = m.end()
        if line[pos:].strip():
            raise PkmError(f"line {no}: cannot read '{line[pos:].strip()}' in '{raw.strip()}'")
        vals, stop = {}, False
        for letter, v in words:
            if letter == "G":
                if v != int(v) or int(v) not in _SUPPORTED_G:
                    raise PkmError(f"line {no}: unsupported word 'G{v:g}'")
                g = int(v)
                if g in (0, 1, 2, 3):
                    mode = g
                elif g == 20:
                    unit = 0.0254
                elif g == 21:
                    unit = 1e-3
                elif g == 90:
                    absolute = True
                elif g == 91:
                    absolute = False
            elif letter == "M":
                if v in (2, 30):
                    stop = True
                else:
                    raise PkmError(f"line {no}: unsupported word 'M{v:g}'")
            elif letter == "N":
                continue
            elif letter in "XYIJRF":
                if letter in vals:
                    raise PkmError(f"line {no}: word '{letter}' given twice")
                vals[letter] = v
            else:
                raise PkmError(f"line {no}: unsupported word '{letter}{v:g}'")
        if "F" in vals:
            if vals["F"] <= 0:
                raise PkmError(f"line {no}: feed F must be > 0")
            feed = vals["F"] * unit / 60.0
        if "X" in vals or "Y" in vals:
            if mode is None:
                raise PkmError(f"line {no}: a move without a motion mode (G0/G1/G2/G3)")
            nx = vals["X"] * unit if "X" in vals else (x if absolute else 0.0)
            ny = vals["Y"] * unit if "Y" in vals else (y if absolute else 0.0)
            if not absolute:
                nx, ny = x + nx, y + ny
            if mode in (0, 1):
                if "I" in vals or "J" in vals or "R" in vals:
                    raise PkmError(f"line {no}: I/J/R on a straight move")
                segs.append(Segment("line", (x, y), (nx, ny), feed=None if mode == 0 else feed, rapid=mode == 0,
                                    line_no=no))
            else:
                if mode in (2, 3) and feed is None:
                    raise PkmError(f"line {no}: an arc before any feed F")
                if "R" in vals:
                    r = vals["R"] * unit
                    dx, dy = nx - x, ny - y
                    dd = math.hypot(dx, dy)
                    if dd == 0 or abs(r) < dd / 2 - 1e-12:
                        raise PkmError(f"line {no}: radius R too small for the arc's end points")
                    h = math.sqrt(max(r * r - dd * dd / 4, 0.0))
                    # centre to the left of the chord for a short CCW arc (or a long CW one)
                    left = (mode == 3) == (r > 0)
                    sgn = 1.0 if left else -1.0
                    cx = x + dx / 2 - sgn * h * dy / dd
                    cy = y + dy / 2 + sgn * h * dx / dd
                else:
                    if "I" not in vals and "J" not in vals:
                        raise PkmError(f"line {no}: an arc needs I/J or R")
                    cx, cy = x + vals.get("I", 0.0) * unit, y + vals.get("J", 0.0) * unit
                    r0, r1 = math.hypot(x - cx, y - cy), math.hypot(nx - cx, ny - cy)
                    if abs(r0 - r1) > 1e-6 * max(r0, 1e-3):
                        raise PkmError(f"line {no}: arc end point is not on the circle (radii {r0:.6g}, {r1:.6g} m)")
                segs.append(Segment("arc", (x, y), (nx, ny), (cx, cy), ccw=mode == 3, feed=feed, line_no=no))
            x, y = nx, ny
        elif any(k in vals for k in "IJR"):
            raise PkmError(f"line {no}: I/J/R without an end point")
        if stop:
            break
    if not segs:
        raise PkmError("the G-code program has no moves")
    return ToolPath(tuple(segs))
