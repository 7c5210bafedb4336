"""Tool paths and the planar G-code reader."""

import math

import numpy as np
import pytest

from pkm import PkmError
from pkm.planning.toolpath import from_description, parse_gcode

GCODE = """% (a small part, mm)
N10 G21 G90 G17
N20 G0 X-100 Y200
N30 G1 X100 F3000 ; top edge
N40 G2 X200 Y100 I0 J-100
N50 G1 Y-100
N60 G3 X100 Y-200 R100
N70 G91 G1 X-200
M30
G1 X999 (ignored after M30)
"""


def test_gcode_with_arcs_parses_to_the_expected_geometry():
    p = parse_gcode(GCODE)
    kinds = [s.kind for s in p.segments]
    assert kinds == ["line", "line", "arc", "line", "arc", "line"]
    g0, top, a1, right, a2, bottom = p.segments
    assert g0.rapid and g0.end == pytest.approx((-0.1, 0.2))
    assert top.feed == pytest.approx(3000 / 1000 / 60)
    assert a1.center == pytest.approx((0.1, 0.1)) and not a1.ccw
    assert a1.length == pytest.approx(math.pi / 2 * 0.1)
    # R100 CCW from (0.2, -0.1) to (0.1, -0.2): R > 0 is the short (90 deg) arc, which runs CCW
    # around (0.2, -0.2) (around (0.1, -0.1) the CCW way would be 270 deg)
    assert a2.center == pytest.approx((0.2, -0.2), abs=1e-12) and a2.ccw
    assert a2.length == pytest.approx(math.pi / 2 * 0.1)
    assert bottom.end == pytest.approx((-0.1, -0.2))  # G91 incremental
    # every sampled point of an arc is on its circle
    t, pts = p.sample(0.05, 0.01)
    assert np.all(np.diff(t) > 0) and pts[-1] == pytest.approx(bottom.end)
    on_arc = np.abs(np.linalg.norm(pts - np.array(a1.center), axis=1) - 0.1) < 1e-12
    assert on_arc.sum() > 10


def test_inches_and_full_circle():
    p = parse_gcode("G20 G90\nG0 X1 Y0\nG3 X1 Y0 I-1 J0 F10\n")
    arc = p.segments[1]
    assert arc.length == pytest.approx(2 * math.pi * 0.0254)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("G1 X1 F100\nG18\n", "line 2: unsupported word 'G18'"),
        ("G1 X1 Z5 F100\n", "line 1: unsupported word 'Z5'"),
        ("G1 X1 F100\nM3\n", "line 2: unsupported word 'M3'"),
        ("X1 Y2\n", "line 1: a move without a motion mode"),
        ("G1 X1 F100\nG2 X2 Y0\n", "line 2: an arc needs I/J or R"),
        ("G1 X1 F100\nG2 X5 Y0 R1\n", "line 2: radius R too small"),
        ("G1 X1 F100\nG2 X3 Y0 I0.5 J0\n", "line 2: arc end point is not on the circle"),
        ("G1 X1 (open\n", "line 1: unbalanced parenthesis"),
        ("G1 X1 Y@ F100\n", "line 1: cannot read"),
        ("G21\n", "no moves"),
    ],
)
def test_bad_gcode_names_the_line(text, needle):
    with pytest.raises(PkmError, match=needle.replace("(", r"\(")):
        parse_gcode(text)


def test_descriptions():
    p = from_description({"segments": [{"line": [[0, 0], [0.1, 0]]},
                                       {"arc": {"center": [0.1, 0.1], "radius": 0.1, "start": -math.pi / 2, "end": 0}},
                                       {"circle": {"center": [0, 0], "radius": 0.05}}]})
    assert p.length == pytest.approx(0.1 + math.pi / 2 * 0.1 + 2 * math.pi * 0.05)
    assert from_description([[0, 0], [1, 0]]).length == pytest.approx(1.0)
    for bad in ({"polyline": [[0, 0]]}, {"segments": [{"spiral": {}}]}, {"nothing": 1}, 3,
                {"polyline": [[0, 0], [1, "x"]]}, {"segments": [{"arc": {"center": [0, 0], "radius": -1, "end": 1}}]}):
        with pytest.raises(PkmError):
            from_description(bad)


def test_sample_bad_arguments():
    p = from_description([[0, 0], [1, 0]])
    for feed, dt in ((0, 0.1), (-1, 0.1), (1, 0), (float("nan"), 0.1)):
        with pytest.raises(PkmError):
            p.sample(feed, dt)
