"""Tool paths on the workpiece (table frame T of docs/model.md section 2) and path descriptions.

A :class:`ToolPath` is a list of line and arc segments in table coordinates
(m), each with its own feed (m/s) or the planner's. Build one from a polyline
or from line/arc/circle primitives (:func:`from_description`), or from CAM
G-code (:func:`parse_gcode`, in :mod:`pkm.planning.gcode`).

Units: lengths in m, angles in rad, feeds in m/s throughout the API (G-code F
and the CLI's ``--feed`` are in mm/min and converted on reading).

Limits: at most :data:`MAX_SEGMENTS` segments per path.
"""

from __future__ import annotations

import math
import numbers
import reprlib
import warnings
from dataclasses import dataclass

import numpy as np

from pkm.errors import PkmError

__all__ = ["MAX_SEGMENTS", "Segment", "ToolPath", "from_description", "parse_gcode", "short"]

#: largest number of segments of a path (G-code moves, polyline points - 1, description items)
MAX_SEGMENTS = 200_000

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 3, 4, 4, 30, 30


def short(v, limit: int = 60) -> str:
    """A bounded text of ``v`` for error messages (strings as is, other values by a bounded repr)."""
    s = v if isinstance(v, str) else _REPR.repr(v)
    return s if len(s) <= limit else s[: limit - 3] + "..."


@dataclass(frozen=True)
class Segment:
    """A line or a circular arc in the table plane.

    Attributes:
        kind: ``"line"`` or ``"arc"``.
        start, end: End points (m).
        center: Arc centre (m), None for lines. When the start and end radii
            differ slightly (rounded CAM output) the radius varies linearly
            along the arc, so both end points are exact.
        ccw: Arc direction (counter-clockwise when True).
        feed_m_s: Feed for this segment (m/s), None for the planner's default.
        rapid: A G0 move (at the planner's rapid speed).
        line_no: Source line (G-code), 0 otherwise.
        sweep: Arc sweep (rad, > 0 counter-clockwise), for arcs of more than one turn; None:
            from the end points and ``ccw`` (less than one turn, or a full circle).

    Raises:
        PkmError: an unknown kind, points that are not two finite numbers (m), an arc without
            a centre, a feed that is not a finite number > 0 (m/s), a sweep against ``ccw``.
    """

    kind: str
    start: tuple
    end: tuple
    center: tuple | None = None
    ccw: bool = True
    feed_m_s: float | None = None
    rapid: bool = False
    line_no: int = 0
    sweep: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("line", "arc"):
            raise PkmError(f"a segment's kind must be 'line' or 'arc', got {short(self.kind)}")
        put = object.__setattr__
        put(self, "start", _point(self.start, "start"))
        put(self, "end", _point(self.end, "end"))
        if self.kind == "arc":
            put(self, "center", _point(self.center, "center"))
        elif self.center is not None:
            raise PkmError(f"a line segment has no center, got {short(self.center)}")
        if not isinstance(self.ccw, (bool, np.bool_)) or not isinstance(self.rapid, (bool, np.bool_)):
            raise PkmError("a segment's ccw and rapid must be True or False")
        put(self, "ccw", bool(self.ccw))
        put(self, "rapid", bool(self.rapid))
        if self.feed_m_s is not None:
            put(self, "feed_m_s", _num(self.feed_m_s, "a segment's feed_m_s (m/s)", positive=True, strings=False))
        if self.sweep is not None:
            w = _num(self.sweep, "a segment's sweep (rad)", strings=False)
            if self.kind != "arc" or w == 0 or (w > 0) != self.ccw:
                raise PkmError(f"a sweep of {w:g} rad needs an arc turning that way (ccw={self.ccw})")
            put(self, "sweep", w)

    def _centre(self) -> tuple:
        """The arc's centre (m); PkmError for an arc built without one."""
        if self.center is None:
            raise PkmError(f"an {self.kind} segment needs a center (m), got None")
        return self.center

    @property
    def feed(self) -> float | None:
        """Deprecated name of :attr:`feed_m_s` (0.1.0), m/s."""
        warnings.warn("Segment.feed is deprecated: use Segment.feed_m_s (m/s)", DeprecationWarning, stacklevel=2)
        return self.feed_m_s

    def _angles(self):
        cx, cy = self._centre()
        a0 = math.atan2(self.start[1] - cy, self.start[0] - cx)
        a1 = math.atan2(self.end[1] - cy, self.end[0] - cx)
        r0 = math.hypot(self.start[0] - cx, self.start[1] - cy)
        r1 = math.hypot(self.end[0] - cx, self.end[1] - cy)
        if self.sweep is not None:
            return a0, self.sweep, r0, r1
        sweep = (a1 - a0) % (2 * math.pi) if self.ccw else -((a0 - a1) % (2 * math.pi))
        if abs(sweep) < 1e-12 and math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]) < 1e-12:
            sweep = 2 * math.pi if self.ccw else -2 * math.pi  # full circle
        return a0, sweep, r0, r1

    @property
    def length(self) -> float:
        """Length (m) (of the arc at its mean radius)."""
        if self.kind == "line":
            return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])
        _, sweep, r0, r1 = self._angles()
        return abs(sweep) * 0.5 * (r0 + r1)

    def at(self, s: np.ndarray) -> np.ndarray:
        """Points (n, 2) at arc lengths s (m) from the start (clipped to the segment)."""
        s = np.atleast_1d(np.asarray(s, float))
        L = self.length
        u = np.clip(s / L, 0.0, 1.0) if L > 0 else np.zeros_like(s)
        if self.kind == "line":
            p0, p1 = np.array(self.start), np.array(self.end)
            return p0 + u[:, None] * (p1 - p0)
        a0, sweep, r0, r1 = self._angles()
        a = a0 + u * sweep
        r = r0 + u * (r1 - r0)
        cx, cy = self._centre()
        out = np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], -1)
        out[u == 1.0] = self.end
        return out

    def tangents(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit tangents at the start and at the end."""
        if self.kind == "line":
            d = np.subtract(self.end, self.start)
            d = d / np.linalg.norm(d)
            return d, d
        a0, sweep, _, _ = self._angles()
        sg = 1.0 if sweep > 0 else -1.0
        a1 = a0 + sweep
        return (sg * np.array([-math.sin(a0), math.cos(a0)]), sg * np.array([-math.sin(a1), math.cos(a1)]))


@dataclass(frozen=True)
class ToolPath:
    """Segments in table coordinates (m).

    Raises:
        PkmError: ``segments`` is not a list/tuple of :class:`Segment`.
    """

    segments: tuple

    def __post_init__(self) -> None:
        segs = self.segments
        if isinstance(segs, (str, bytes, dict)) or not isinstance(segs, (list, tuple)):
            raise PkmError(f"a ToolPath's segments must be a tuple of Segment, got {short(segs)}")
        if len(segs) > MAX_SEGMENTS:
            raise PkmError(f"a ToolPath has {len(segs)} segments, more than the limit {MAX_SEGMENTS}")
        for i, sg in enumerate(segs):
            if not isinstance(sg, Segment):
                raise PkmError(f"a ToolPath's segments[{i}] must be a Segment, got {short(sg)}")
        object.__setattr__(self, "segments", tuple(segs))

    @property
    def length(self) -> float:
        """Total length (m)."""
        return float(sum(s.length for s in self.segments))

    def sample(self, feed: float, dt: float, rapid: float | None = None, max_samples: int | None = None):
        """Sample the path in time at constant feeds (no acceleration limits; the planner does better).

        Args:
            feed: Default feed (m/s) for segments without their own.
            dt: Time step (s).
            rapid: Speed of G0 moves (m/s); default 5 x feed.
            max_samples: Largest number of samples (default the planner's ``MAX_SAMPLES``).

        Returns:
            (t, points): times (s) from 0, and points (n, 2) on the path, m; the
            last sample is the path's end.
        """
        from pkm.planning.limits import MAX_SAMPLES

        feed = _num(feed, "feed (m/s)", positive=True, strings=False)
        dt = _num(dt, "dt (s)", positive=True, strings=False)
        rapid = 5 * feed if rapid is None else _num(rapid, "rapid (m/s)", positive=True, strings=False)
        segs = [s for s in self.segments if s.length > 0]
        if not segs:
            raise PkmError("the tool path is empty")
        speeds = [rapid if s.rapid else (s.feed_m_s or feed) for s in segs]
        durations = [s.length / v for s, v in zip(segs, speeds, strict=True)]
        T = float(sum(durations))
        n = T / dt + 2
        if max_samples is None:
            limit = MAX_SAMPLES
        elif isinstance(max_samples, (bool, np.bool_)) or not isinstance(max_samples, numbers.Integral):
            raise PkmError(f"max_samples must be an integer, got {short(max_samples)}")
        elif not 2 <= max_samples <= MAX_SAMPLES:
            raise PkmError(f"max_samples must be in [2, {MAX_SAMPLES}], got {short(max_samples)}")
        else:
            limit = int(max_samples)
        if not n <= limit:
            raise PkmError(
                f"sampling the path would take {n:.3g} samples, more than the limit {limit} (raise dt or the feed)"
            )
        t = np.arange(0.0, T, dt)
        if T - t[-1] > 1e-12:
            t = np.append(t, T)
        out = np.empty((t.size, 2))
        t0 = 0.0
        for s, v, d in zip(segs, speeds, durations, strict=True):
            m = (t >= t0 - 1e-12) & (t <= t0 + d + 1e-12)
            out[m] = s.at(np.clip((t[m] - t0) * v, 0.0, s.length))
            t0 += d
        return t, out


def parse_gcode(text: str, start=(0.0, 0.0)) -> ToolPath:
    """Parse planar CAM G-code: see :func:`pkm.planning.gcode.parse_gcode`."""
    from pkm.planning.gcode import _parse_gcode

    return _parse_gcode(text, start, stacklevel=3)


# -- path descriptions ------------------------------------------------------------------------
def _num(v, what: str, positive: bool = False, strings: bool = True) -> float:
    """A finite real number (numeric strings such as ``"1e-2"`` are read as numbers when ``strings``)."""
    if isinstance(v, bool) or not isinstance(v, (numbers.Real, str) if strings else numbers.Real):
        raise PkmError(f"{what} must be a number, got {short(v)}")
    if isinstance(v, str) and (not v.isascii() or "_" in v or ":" in v):  # no "１", "1_0", sexagesimal "1:30"
        raise PkmError(f"{what} must be a number, got {short(v)}")
    try:
        x = float(v)
    except (ValueError, OverflowError):
        raise PkmError(f"{what} must be a number, got {short(v)}") from None
    if not math.isfinite(x):
        raise PkmError(f"{what} must be finite, got {short(v)}")
    if positive and not x > 0:
        raise PkmError(f"{what} must be > 0, got {short(v)}")
    return x


def _point(v, what: str) -> tuple:
    """A segment's point: two finite real numbers (m), as floats (no strings)."""
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__len__") or len(v) != 2:
        raise PkmError(f"a segment's {what} must be a point (x, y) in m, got {short(v)}")
    return (
        _num(v[0], f"a segment's {what}[0] (m)", strings=False),
        _num(v[1], f"a segment's {what}[1] (m)", strings=False),
    )


def _pt(v, what: str) -> tuple:
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__len__") or len(v) != 2:
        raise PkmError(f"{what} must be a point [x, y] in m, got {short(v)}")
    return (_num(v[0], f"{what}[0]"), _num(v[1], f"{what}[1]"))


def _feed(d: dict, what: str, default):
    keys = [k for k in ("feed", "feed_m_s") if k in d]
    if len(keys) > 1:
        raise PkmError(f"{what}: give 'feed' or 'feed_m_s', not both")
    return _num(d[keys[0]], f"{what}.{keys[0]} (m/s)", positive=True) if keys else default


def _arc(item: dict, kind: str, what: str, feed) -> Segment:
    a = item[kind]
    if not isinstance(a, dict):
        raise PkmError(
            f"{what}.{kind} must be a mapping with center, radius, start" + (", end" if kind == "arc" else "")
        )
    allowed = {"center", "radius", "start", "ccw"} | ({"end"} if kind == "arc" else set())
    extra = sorted(map(str, set(a) - allowed))
    if extra:
        raise PkmError(f"{what}.{kind}: unknown key '{short(extra[0], 30)}' (allowed: {', '.join(sorted(allowed))})")
    for k in ("center", "radius") + (("end",) if kind == "arc" else ()):
        if k not in a:
            raise PkmError(f"{what}.{kind}: missing '{k}'")
    c = _pt(a["center"], f"{what}.{kind}.center")
    r = _num(a["radius"], f"{what}.{kind}.radius (m)", positive=True)
    a0 = _num(a.get("start", 0.0), f"{what}.{kind}.start (rad)")
    a1 = _num(a["end"], f"{what}.{kind}.end (rad)") if kind == "arc" else a0
    ccw = a.get("ccw", True)
    if not isinstance(ccw, bool):
        raise PkmError(f"{what}.{kind}.ccw must be true or false, got {short(ccw)}")
    if kind == "arc" and abs(a1 - a0) < 1e-12:
        raise PkmError(f"{what}.arc: start and end angles are equal (use 'circle' for a full circle)")
    p0 = (c[0] + r * math.cos(a0), c[1] + r * math.sin(a0))
    p1 = (c[0] + r * math.cos(a1), c[1] + r * math.sin(a1))
    sweep = None
    if kind == "arc" and abs(a1 - a0) > 2 * math.pi:  # more than one turn: end - start, not modulo 2 pi
        if (a1 > a0) != ccw:
            raise PkmError(
                f"{what}.arc: end - start = {a1 - a0:g} rad turns {'clockwise' if a1 < a0 else 'counter-clockwise'} "
                f"more than once but ccw is {str(ccw).lower()}"
            )
        sweep = a1 - a0
    return Segment("arc", p0, p1, c, ccw, feed_m_s=feed, sweep=sweep)


def _seq(v, what: str):
    if isinstance(v, (str, bytes, dict)) or not isinstance(v, (list, tuple)):
        raise PkmError(f"{what} must be a list, got {short(v)}")
    if len(v) > MAX_SEGMENTS + 1:
        raise PkmError(f"{what} has {len(v)} items, more than the limit {MAX_SEGMENTS + 1}")
    return v


def from_description(desc) -> ToolPath:
    """A path from plain data (m, rad, m/s), e.g. a parsed JSON or YAML document.

    Forms: a list of points, ``{"polyline": [[x, y], ...]}`` or
    ``{"segments": [...]}`` with items ``{"line": [[x0, y0], [x1, y1]]}``,
    ``{"arc": {"center": [x, y], "radius": r, "start": a0, "end": a1, "ccw": true}}`` and
    ``{"circle": {"center": [x, y], "radius": r, "start": a0}}``; an optional
    ``"feed"`` (m/s; alias ``"feed_m_s"``) per item or at the top. Numbers may
    be numeric strings (YAML 1.1 reads ``1e-2`` as one).

    Raises:
        PkmError: a malformed entry, named (``segments[3].arc.radius``); at most
            :data:`MAX_SEGMENTS` segments.
    """
    if isinstance(desc, (list, tuple)):
        desc = {"polyline": desc}
    if not isinstance(desc, dict):
        raise PkmError(f"a path description must be a mapping or a list of points, got {type(desc).__name__}")
    known = {"polyline", "segments", "feed", "feed_m_s"}
    extra = sorted(map(str, set(desc) - known))
    if extra:
        raise PkmError(
            f"unknown key '{short(extra[0], 30)}' in the path description (allowed: {', '.join(sorted(known))})"
        )
    if ("polyline" in desc) == ("segments" in desc):
        raise PkmError("a path description needs exactly one of 'polyline' or 'segments'")
    feed = _feed(desc, "the path", None)
    segs = []
    if "polyline" in desc:
        pts = [_pt(p, f"polyline[{i}]") for i, p in enumerate(_seq(desc["polyline"], "polyline"))]
        if len(pts) < 2:
            raise PkmError("a polyline needs at least two points")
        segs = [Segment("line", a, b, feed_m_s=feed) for a, b in zip(pts, pts[1:], strict=False) if a != b]
    else:
        for i, item in enumerate(_seq(desc["segments"], "segments")):
            what = f"segments[{i}]"
            kinds = [k for k in item if k not in ("feed", "feed_m_s")] if isinstance(item, dict) else []
            if not isinstance(item, dict) or len(kinds) != 1:
                raise PkmError(f"{what} must be a mapping with one of 'line', 'arc', 'circle' (and 'feed')")
            f = _feed(item, what, feed)
            kind = kinds[0]
            if kind == "line":
                ends = item["line"]
                if isinstance(ends, (str, bytes, dict)) or not isinstance(ends, (list, tuple)) or len(ends) != 2:
                    raise PkmError(f"{what}.line must be two points [[x0, y0], [x1, y1]], got {short(ends)}")
                a, b = _pt(ends[0], f"{what}.line[0]"), _pt(ends[1], f"{what}.line[1]")
                if a != b:
                    segs.append(Segment("line", a, b, feed_m_s=f))
            elif kind in ("arc", "circle"):
                segs.append(_arc(item, kind, what, f))
            else:
                raise PkmError(f"{what}: unknown kind '{short(str(kind), 30)}' (line, arc, circle)")
    if not segs:
        raise PkmError("the path description has no segment of non-zero length")
    return ToolPath(tuple(segs))
