"""CAM G-code reader: realistic post-processor output, units and incremental mode, hostile input."""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from pkm.errors import PkmError, PkmWarning
from pkm.planning import gcode
from pkm.planning.gcode import parse_gcode

CAM = Path(__file__).parent / "data" / "cam"
IN = 0.0254


def _parse(text):
    """Parse, returning the path and the list of PkmWarnings."""
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        p = parse_gcode(text)
    return p, [x for x in w if issubclass(x.category, PkmWarning)]


def _ends(p):
    return np.array([s.end for s in p.segments])


def test_fanuc_contour():
    p, w = _parse((CAM / "fanuc_contour.nc").read_text())
    assert len(w) == 1 and "ignored 4 Z word(s)" in str(w[0].message) and "line 7" in str(w[0].message)
    assert [s.kind for s in p.segments] == ["line", "line", "arc", "line", "arc", "line"]
    assert p.segments[0].rapid and p.segments[1].feed_m_s == pytest.approx(3000 / 60000)
    # by hand: rapid from (0, 0) to (-0.1, 0.2), 0.2 line, quarter arc r 0.1, 0.2 line, quarter arc r 0.1, 0.2 line
    assert p.length == pytest.approx(math.hypot(0.1, 0.2) + 0.6 + math.pi * 0.1, abs=1e-12)
    assert _ends(p) == pytest.approx(
        np.array([[-0.1, 0.2], [0.1, 0.2], [0.2, 0.1], [0.2, -0.1], [0.1, -0.2], [-0.1, -0.2]]), abs=1e-12
    )
    assert p.segments[2].center == pytest.approx((0.1, 0.1)) and not p.segments[2].ccw
    assert p.segments[4].center == pytest.approx((0.2, -0.2), abs=1e-12) and p.segments[4].ccw


def test_the_z_warning_names_the_callers_line():
    from pkm.planning import toolpath

    for parse in (gcode.parse_gcode, toolpath.parse_gcode):  # the reader and its re-export
        with pytest.warns(PkmWarning, match="ignored 1 Z word") as rec:
            parse("G1 X1 Y0 Z-1 F100\n")
        assert [r.filename for r in rec] == [__file__], parse.__module__


def test_inch_pocket_with_incremental_moves():
    p, w = _parse((CAM / "inch_pocket.nc").read_text())
    assert len(w) == 1 and "ignored 5 Z word(s)" in str(w[0].message)
    # (-2, 2) in; G91: +4 in X; CW R2 quarter to (4, 0); -2 in Y; CW quarter to (2, -4); -4 in X
    expect = np.array([[-2, 2], [2, 2], [4, 0], [4, -2], [2, -4], [-2, -4]]) * IN
    assert _ends(p) == pytest.approx(expect, abs=1e-12)
    assert p.segments[2].center == pytest.approx((2 * IN, 0.0), abs=1e-12)
    assert p.segments[4].center == pytest.approx((2 * IN, -2 * IN), abs=1e-12)
    assert p.length == pytest.approx((math.sqrt(8) + 10 + 2 * math.pi) * IN, abs=1e-12)
    assert p.segments[1].feed_m_s == pytest.approx(60 * IN / 60)  # F60. in/min


def test_mm_circles_full_circle_without_end_point():
    p, w = _parse((CAM / "mm_circles.nc").read_text())
    assert len(w) == 1 and "ignored 5 Z word(s)" in str(w[0].message)
    circle = p.segments[1]
    assert circle.kind == "arc" and circle.center == pytest.approx((0.0, 0.0))
    assert circle.length == pytest.approx(2 * math.pi * 0.05)
    assert p.length == pytest.approx(0.05 + 2 * math.pi * 0.05 + math.hypot(0.1, 0.15) + 0.2 + math.pi * 0.05 * 2)
    half = p.segments[4]
    pts = half.at(np.linspace(0, half.length, 9))
    assert np.allclose(np.linalg.norm(pts - [0.05, -0.1], axis=1), 0.05) and pts[:, 0].max() == pytest.approx(0.1)


def test_inch_incremental_equals_mm_absolute():
    mm_abs = """G21 G90
G0 X25.4 Y-12.7
G1 X76.2 Y-12.7 F254
G3 X127 Y38.1 I0 J50.8
G2 X177.8 Y88.9 R50.8
G1 X25.4 Y88.9
"""
    in_inc = """G20 G91
G0 X1 Y-0.5
G1 X2 F10
G3 X2 Y2 I0 J2
G2 X2 Y2 R2
G1 X-6
"""
    a, b = parse_gcode(mm_abs), parse_gcode(in_inc)
    assert len(a.segments) == len(b.segments) == 5
    for s, t in zip(a.segments, b.segments, strict=True):
        assert (s.kind, s.ccw, s.rapid) == (t.kind, t.ccw, t.rapid)
        assert s.start == pytest.approx(t.start, abs=1e-12) and s.end == pytest.approx(t.end, abs=1e-12)
        if s.center:
            assert s.center == pytest.approx(t.center, abs=1e-12)
        assert (s.feed_m_s or 0) == pytest.approx(t.feed_m_s or 0)
    assert a.length == pytest.approx(b.length, abs=1e-12)


def test_rounded_arc_radii_are_blended_to_exact_end_points():
    p = parse_gcode("G1 X10 Y0 F100\nG2 X0 Y-10.002 I-10 J0\n")
    arc = p.segments[1]
    assert arc.at(np.array([arc.length]))[0] == pytest.approx((0.0, -0.010002), abs=1e-15)


def test_no_warning_without_z():
    _, w = _parse("G1 X1 F100\n")
    assert w == []


@pytest.mark.parametrize(
    "text, needle",
    [
        ("G1 X1 F100\nG18\n", "line 2: unsupported word 'G18' (only the XY plane"),
        ("G1 X1 F100\nG19 X2\n", "line 2: unsupported word 'G19'"),
        ("G1 X1 F100\nG41 D1 X2\n", "line 2: unsupported word 'G41' (cutter compensation"),
        ("G1 X1 F100\nG42 X2\n", "line 2: unsupported word 'G42'"),
        ("G1 X1 F100\nG81 X2 Y2 Z-5 R1\n", "line 2: unsupported word 'G81' (drilling cycles"),
        ("G1 X1 F100\nG83 X2 Y2 Z-5 Q1\n", "line 2: unsupported word 'G83'"),
        ("G93 G1 X1 F100\n", "line 1: unsupported word 'G93'"),
        ("G54 G1 X1 F100\nG55 X2\n", "line 2: a second work offset G55"),
        ("G1 X1 F100\nG28 X0 Y0\n", "line 2: G28"),
        ("G1 X1 F100\nM98 P100\n", "line 2: unsupported word 'M98'"),
        ("G1 X1 F100\nG0 G1 X2\n", "line 2: two motion modes"),
        ("G1 X1 F100\nQ5\n", "line 2: unsupported word 'Q5'"),
        ("G1 X1 F100\nG1 X1" + "0" * 400 + "\n", "line 2: the number in word 'X' overflows"),
        ("G1 X1 F1" + "9" * 400 + "\n", "line 1: the number in word 'F' overflows"),
        ("G1 X10 F100\nG2 X10 Y0 I0 J0\n", "line 2: zero-radius arc"),
        ("G1 X10 F100\nG2 X20 Y0 R0\n", "line 2: zero-radius arc"),
        ("G1 X10 F100\nG2 X20 Y0 R5 I5\n", "line 2: an arc with both R and I/J"),
        ("G1 X1 F100\nG2 X3 Y0 I0.5 J0\n", "line 2: arc end point is not on the circle"),
        ("G1 X1 F100\nG2 X5 Y0 R1\n", "line 2: radius R too small"),
        ("G1 X1 F100\nG2 X2 Y0\n", "line 2: an arc needs I/J or R"),
        ("X1 Y2\n", "line 1: a move without a motion mode"),
        ("G1 X1 (open\n", "line 1: unbalanced parenthesis"),
        ("G1 X1 Y@ F100\n", "line 1: cannot read"),
        ("G1 X1 F0\n", "line 1: feed F must be > 0"),
        ("G1 X1 X2 F100\n", "line 1: word 'X' given twice"),
        ("G1 X1 F100\nG1 I2\n", "line 2: I/J/R without an arc move"),
        ("G21 G90\nG0 Z5\n", "no moves in XY"),
    ],
)
def test_bad_gcode_names_the_line(text, needle):
    with pytest.raises(PkmError) as e, warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        parse_gcode(text)
    assert needle in str(e.value)
    assert len(str(e.value)) < 200  # bounded, whatever the input


def test_message_of_a_huge_line_is_bounded():
    with pytest.raises(PkmError) as e:
        parse_gcode("G1 X1 F100\nG1 X1 " + "@" * 100_000 + "\n")
    assert "line 2" in str(e.value) and len(str(e.value)) < 200


def test_size_limits(monkeypatch):
    monkeypatch.setattr(gcode, "MAX_SEGMENTS", 10)
    prog = "G1 F100\n" + "".join(f"X{i} Y{i % 2}\n" for i in range(1, 20))
    with pytest.raises(PkmError, match="line 12: more than 10 moves"):
        parse_gcode(prog)
    monkeypatch.setattr(gcode, "MAX_CHARS", 50)
    with pytest.raises(PkmError, match="more than the limit 50"):
        parse_gcode(prog)


def test_not_text():
    with pytest.raises(PkmError, match="must be text"):
        parse_gcode(b"G1 X1")


@pytest.mark.parametrize("offset", ["G54", "G55", "G56", "G57", "G58", "G59"])
def test_every_work_offset_is_accepted_once(offset):
    """CAM posts pick one of G54-G59; the path is the same whichever (the machine's offset, not the part's)."""
    p, w = _parse(
        f"%\nO1000 (PART)\nG21 G90 G17 {offset}\nT1 M6\nS1000 M3 M8\nG1 X0 Y300 F600\nG1 X10\nM5 M9\nM30\n%\n"
    )
    assert w == []
    np.testing.assert_allclose(_ends(p)[-1][:2], [0.010, 0.300], atol=1e-12)


# -- issue 21: start and digits ------------------------------------------------------------------
@pytest.mark.parametrize(
    "start",
    [(float("nan"), 0), (float("inf"), 0), "ab", None, (1, 2, 3), (1j, 0), (True, 0), ("0", 0)],
)
def test_start_is_validated(start):
    from pkm.planning.toolpath import parse_gcode

    with pytest.raises(PkmError, match="start"):
        parse_gcode("G1 X1 Y1", start=start)


@pytest.mark.parametrize("text", ["G1 X\uff11 Y0", "G1 X\u0661 Y0", "G\uff11 X1", "G1 X1 Y\u0660"])
def test_only_ascii_digits(text):
    from pkm.planning.toolpath import parse_gcode

    with pytest.raises(PkmError, match="cannot read"):
        parse_gcode(text)
