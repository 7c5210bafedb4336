"""Reader of planar CAM G-code (Fanuc-style post-processor output) into a tool path.

Accepted (the machine is planar, so nothing here changes the XY path):

- ``%`` tape marks, program numbers ``O1000``, line numbers ``N10``, comments
  ``( ... )`` and after ``;``;
- motion ``G0 G1 G2 G3`` (arcs by ``I``/``J`` centre offsets, always incremental,
  or by radius ``R``; ``G2``/``G3`` with ``I``/``J`` and no end point is a full circle);
- modes ``G17`` (XY plane), ``G20``/``G21`` (inch/mm), ``G90``/``G91``
  (absolute/incremental), ``G94`` (feed per minute), ``G40`` (cutter compensation
  off), ``G43 H..``/``G49`` (tool length, acts on Z only), ``G80`` (cycles off),
  one work offset ``G54``-``G59`` (taken as the table frame T); ``G28`` with Z only;
- ``T``, ``M6``, ``S``, ``M3 M4 M5``, ``M7 M8 M9``, ``M2``/``M30`` (end: later lines
  are ignored);
- ``F`` in the current unit per minute (mm/min or in/min), kept in m/s.

``Z`` words are ignored (one :class:`~pkm.errors.PkmWarning` saying how many).
Anything that would change the path and is not supported (planes ``G18``/``G19``,
cutter compensation ``G41``/``G42``, drilling cycles ``G81``-``G89``, inverse-time
feed, a second work offset, ...) is a :class:`~pkm.errors.PkmError` naming the line.

Limits (refused with a :class:`~pkm.errors.PkmError` before the work is done):
:data:`MAX_CHARS` characters of program, :data:`MAX_SEGMENTS` moves.
"""

from __future__ import annotations

import math
import numbers
import re
import warnings

import numpy as np

from pkm.errors import PkmError, PkmWarning
from pkm.planning.toolpath import MAX_SEGMENTS, Segment, ToolPath, short

__all__ = ["ARC_RADIUS_TOLERANCE_M", "MAX_CHARS", "MAX_SEGMENTS", "parse_gcode"]

#: largest program accepted, characters
MAX_CHARS = 20_000_000
#: largest difference between an arc's start and end radii (m), beyond the relative 1e-5
ARC_RADIUS_TOLERANCE_M = 5e-6

_WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))", re.ASCII)  # ASCII digits only
_MOTION = {0, 1, 2, 3}
_IGNORED_G = {17, 40, 49, 80, 94}
_OFFSETS = {54, 55, 56, 57, 58, 59}
_WHY_G = {
    18: "only the XY plane (G17) is supported",
    19: "only the XY plane (G17) is supported",
    41: "cutter compensation is not supported",
    42: "cutter compensation is not supported",
    93: "only feed per minute (G94) is supported",
    95: "only feed per minute (G94) is supported",
}
_ACCEPTED_M = {3, 4, 5, 6, 7, 8, 9}
_END_M = {2, 30}


def _start(start) -> tuple[float, float]:
    """``start`` as two finite floats (m); PkmError naming ``start`` otherwise."""
    if isinstance(start, (str, bytes, dict)) or not isinstance(start, (tuple, list, np.ndarray)) or len(start) != 2:
        raise PkmError(f"start must be a point (x, y) in m, got {short(start)}")
    out = []
    for i, v in enumerate(start):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            raise PkmError(f"start[{i}] must be a real number (m), got {short(v)}")
        f = float(v)
        if not math.isfinite(f):
            raise PkmError(f"start[{i}] must be finite (m), got {short(v)}")
        out.append(f)
    return out[0], out[1]


def _bad(no: int, raw: str, what: str) -> PkmError:
    return PkmError(f"line {no}: {what} in '{short(raw.strip(), 60)}'")


def _words(no: int, raw: str, line: str) -> list[tuple[str, float, str]]:
    """(letter, value, text) of every word of a cleaned line."""
    pos, words = 0, []
    for m in _WORD.finditer(line):
        if line[pos : m.start()].strip():
            raise _bad(no, raw, f"cannot read '{short(line[pos : m.start()].strip(), 20)}'")
        text = m.group(2)
        v = float(text)
        if not math.isfinite(v):
            raise PkmError(f"line {no}: the number in word '{m.group(1).upper()}' overflows ({len(text)} characters)")
        words.append((m.group(1).upper(), v, f"{m.group(1).upper()}{short(text, 20)}"))
        pos = m.end()
    if line[pos:].strip():
        raise _bad(no, raw, f"cannot read '{short(line[pos:].strip(), 20)}'")
    return words


def _clean(no: int, raw: str) -> str:
    line = re.sub(r"\([^()]*\)", " ", raw).split(";", 1)[0].strip()
    if "(" in line or ")" in line:
        raise _bad(no, raw, "unbalanced parenthesis")
    return line


def _arc_centre(no, mode, x, y, nx, ny, vals, unit):
    """Centre of an arc from (x, y) to (nx, ny) (m) by R or I/J."""
    if "R" in vals:
        if "I" in vals or "J" in vals:
            raise PkmError(f"line {no}: an arc with both R and I/J")
        r = vals["R"] * unit
        dx, dy = nx - x, ny - y
        dd = math.hypot(dx, dy)
        if r == 0:
            raise PkmError(f"line {no}: zero-radius arc (R0)")
        if dd == 0:
            raise PkmError(f"line {no}: an R arc needs an end point different from its start (use I/J for a circle)")
        if abs(r) < dd / 2 * (1 - 1e-9):
            raise PkmError(
                f"line {no}: radius R too small for the arc's end points "
                f"(|R| = {abs(r):.6g} m, half chord {dd / 2:.6g} m)"
            )
        h = math.sqrt(max(r * r - dd * dd / 4, 0.0))
        # centre to the left of the chord for a short CCW arc (or a long CW one)
        sgn = 1.0 if (mode == 3) == (r > 0) else -1.0
        return x + dx / 2 - sgn * h * dy / dd, y + dy / 2 + sgn * h * dx / dd
    if "I" not in vals and "J" not in vals:
        raise PkmError(f"line {no}: an arc needs I/J or R")
    cx, cy = x + vals.get("I", 0.0) * unit, y + vals.get("J", 0.0) * unit
    r0, r1 = math.hypot(x - cx, y - cy), math.hypot(nx - cx, ny - cy)
    if r0 == 0:
        raise PkmError(f"line {no}: zero-radius arc (I and J are 0)")
    if abs(r0 - r1) > ARC_RADIUS_TOLERANCE_M + 1e-5 * r0:
        raise PkmError(f"line {no}: arc end point is not on the circle (radii {r0:.6g}, {r1:.6g} m)")
    return cx, cy


def parse_gcode(text: str, start=(0.0, 0.0)) -> ToolPath:
    """Parse planar CAM G-code (see the module docstring) into a :class:`ToolPath` (table frame, m).

    Args:
        text: The program.
        start: Tool position before the first move (m, table frame).

    Returns:
        The path; each segment keeps its source line (``line_no``) and its feed
        (``feed_m_s``, None for the planner's default; rapids have ``rapid=True``).

    Raises:
        PkmError: an unsupported or malformed word, a bad arc, a number that
            overflows, or a program over the size limits, naming the line.

    Warns:
        PkmWarning: once, when Z words were ignored (how many, first line),
            attributed to the caller's line.
    """
    return _parse_gcode(text, start, stacklevel=3)


def _parse_gcode(text: str, start, stacklevel: int) -> ToolPath:
    """:func:`parse_gcode`, warning at ``stacklevel`` (1: here; 3: the caller of a one-call wrapper)."""
    if not isinstance(text, str):
        raise PkmError(f"G-code must be text, got {type(text).__name__}")
    if len(text) > MAX_CHARS:
        raise PkmError(f"the G-code program has {len(text)} characters, more than the limit {MAX_CHARS}")
    unit, absolute, mode, feed, offset = 1e-3, True, None, None, None
    x, y = _start(start)
    segs: list[Segment] = []
    z_words, z_first = 0, 0
    for no, raw in enumerate(text.splitlines(), 1):
        line = _clean(no, raw)
        if not line or line == "%":
            continue
        words = _words(no, raw, line)
        if words and words[0][0] == "O":
            words = words[1:]  # program number
        vals: dict[str, float] = {}
        stop, motion, home = False, None, False
        for letter, v, wtext in words:
            if letter == "G":
                g = int(v) if v == int(v) else None
                if g in _MOTION:
                    if motion is not None:
                        raise PkmError(f"line {no}: two motion modes (G{motion} and {wtext})")
                    motion = g
                elif g == 20:
                    unit = 0.0254
                elif g == 21:
                    unit = 1e-3
                elif g == 90:
                    absolute = True
                elif g == 91:
                    absolute = False
                elif g == 43:
                    pass  # tool length offset: acts on Z only
                elif g == 28:
                    home = True
                elif g in _OFFSETS:
                    if offset is not None and offset != g:
                        raise PkmError(
                            f"line {no}: a second work offset {wtext} after G{offset} is not supported "
                            "(the path must be in one coordinate system)"
                        )
                    offset = g
                elif g in _IGNORED_G:
                    pass
                elif g is not None and 81 <= g <= 89:
                    raise PkmError(f"line {no}: unsupported word '{wtext}' (drilling cycles are not supported)")
                else:
                    why = _WHY_G.get(g) if g is not None else None
                    raise PkmError(f"line {no}: unsupported word '{wtext}'" + (f" ({why})" if why else ""))
            elif letter == "M":
                m = int(v) if v == int(v) else None
                if m in _END_M:
                    stop = True
                elif m not in _ACCEPTED_M:
                    raise PkmError(f"line {no}: unsupported word '{wtext}'")
            elif letter in "NTSH":
                continue
            elif letter == "Z":
                z_words += 1
                z_first = z_first or no
            elif letter in "XYIJRF":
                if letter in vals:
                    raise PkmError(f"line {no}: word '{letter}' given twice")
                vals[letter] = v
            else:
                raise PkmError(f"line {no}: unsupported word '{wtext}'")
        if home and ("X" in vals or "Y" in vals):
            raise PkmError(f"line {no}: G28 (return to reference) in X/Y is not supported; only Z")
        if motion is not None:
            mode = motion
        if "F" in vals:
            if not vals["F"] > 0:
                raise PkmError(f"line {no}: feed F must be > 0")
            feed = vals["F"] * unit / 60.0
        has_xy = "X" in vals or "Y" in vals
        circle = not has_xy and mode in (2, 3) and motion is not None and ("I" in vals or "J" in vals)
        if has_xy or circle:
            if mode is None:
                raise PkmError(f"line {no}: a move without a motion mode (G0/G1/G2/G3)")
            nx = vals["X"] * unit if "X" in vals else (x if absolute else 0.0)
            ny = vals["Y"] * unit if "Y" in vals else (y if absolute else 0.0)
            if not absolute:
                nx, ny = x + nx, y + ny
            if not (math.isfinite(nx) and math.isfinite(ny)):
                raise PkmError(f"line {no}: the end point overflows")
            if mode in (0, 1):
                if "I" in vals or "J" in vals or "R" in vals:
                    raise PkmError(f"line {no}: I/J/R on a straight move")
                seg = Segment(
                    "line", (x, y), (nx, ny), feed_m_s=None if mode == 0 else feed, rapid=mode == 0, line_no=no
                )
            else:
                if feed is None:
                    raise PkmError(f"line {no}: an arc before any feed F")
                c = _arc_centre(no, mode, x, y, nx, ny, vals, unit)
                seg = Segment("arc", (x, y), (nx, ny), c, ccw=mode == 3, feed_m_s=feed, line_no=no)
            if seg.length > 0:
                if len(segs) >= MAX_SEGMENTS:
                    raise PkmError(f"line {no}: more than {MAX_SEGMENTS} moves (the limit)")
                segs.append(seg)
            x, y = nx, ny
        elif any(k in vals for k in "IJR"):
            raise PkmError(f"line {no}: I/J/R without an arc move")
        if stop:
            break
    if z_words:
        warnings.warn(
            f"ignored {z_words} Z word(s) (first on line {z_first}): the machine is planar, "
            "the path is the XY projection",
            PkmWarning,
            stacklevel=stacklevel,
        )
    if not segs:
        raise PkmError("the G-code program has no moves in XY")
    return ToolPath(tuple(segs))
