"""Tool paths and path descriptions (the G-code reader: test_gcode.py)."""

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
    assert top.feed_m_s == pytest.approx(3000 / 1000 / 60)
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


def test_descriptions():
    p = from_description(
        {
            "segments": [
                {"line": [[0, 0], [0.1, 0]]},
                {"arc": {"center": [0.1, 0.1], "radius": 0.1, "start": -math.pi / 2, "end": 0}},
                {"circle": {"center": [0, 0], "radius": 0.05}},
            ]
        }
    )
    assert p.length == pytest.approx(0.1 + math.pi / 2 * 0.1 + 2 * math.pi * 0.05)
    assert from_description([[0, 0], [1, 0]]).length == pytest.approx(1.0)
    for bad in (
        {"polyline": [[0, 0]]},
        {"segments": [{"spiral": {}}]},
        {"nothing": 1},
        3,
        {"polyline": [[0, 0], [1, "x"]]},
        {"segments": [{"arc": {"center": [0, 0], "radius": -1, "end": 1}}]},
    ):
        with pytest.raises(PkmError):
            from_description(bad)


def test_sample_bad_arguments():
    p = from_description([[0, 0], [1, 0]])
    for feed, dt in ((0, 0.1), (-1, 0.1), (1, 0), (float("nan"), 0.1), (10**400, 0.1), (1, 10**400), (True, 0.1)):
        with pytest.raises(PkmError):
            p.sample(feed, dt)
    with pytest.raises(PkmError, match="rapid"):
        p.sample(1.0, 0.1, rapid=-1.0)


def test_segment_feed_is_the_deprecated_name_of_feed_m_s():
    (seg,) = from_description({"feed": 0.03, "polyline": [[0, 0], [1, 0]]}).segments
    assert seg.feed_m_s == 0.03
    with pytest.warns(DeprecationWarning, match="feed_m_s"):
        assert seg.feed == 0.03


@pytest.mark.parametrize(
    "desc, needle",
    [
        ({"segments": [{"line": [[0, 0], [1, 0], [2, 0]]}]}, "segments[0].line must be two points"),
        ({"segments": [{"line": 5}]}, "segments[0].line must be two points"),
        ({"polyline": 5}, "polyline must be a list"),
        ({"polyline": "abc"}, "polyline must be a list"),
        ({"polyline": [[0, 0], [1, 2, 3]]}, "polyline[1] must be a point"),
        ({"polyline": [[0, 0], [1, float("nan")]]}, "polyline[1][1] must be finite"),
        ({"polyline": [[0, 0], [1, "1e999"]]}, "polyline[1][1] must be finite"),
        ({"polyline": [[0, 0], [True, 1]]}, "polyline[1][0] must be a number"),
        (
            {"segments": [{"arc": {"center": [0, 0], "radius": 1, "start": 0, "end": float("inf")}}]},
            "segments[0].arc.end (rad) must be finite",
        ),
        (
            {"segments": [{"arc": {"center": [0, 0], "radius": 1, "start": 0, "end": 0}}]},
            "start and end angles are equal",
        ),
        ({"segments": [{"arc": {"center": [0, 0], "radius": 0, "end": 1}}]}, "segments[0].arc.radius (m) must be > 0"),
        ({"segments": [{"arc": {"center": [0, 0], "radius": 1}}]}, "segments[0].arc: missing 'end'"),
        ({"segments": [{"arc": {"center": [0, 0], "radius": 1, "end": 1, "radious": 2}}]}, "unknown key 'radious'"),
        ({"segments": [{"circle": {"center": [0, 0], "radius": 1, "ccw": "no"}}]}, "ccw must be true or false"),
        ({"segments": [{"circle": [0, 0]}]}, "segments[0].circle must be a mapping"),
        ({"segments": [{"line": [[0, 0], [1, 0]], "feed": "fast"}]}, "segments[0].feed (m/s) must be a number"),
        ({"segments": [{"line": [[0, 0], [1, 0]], "feed": -1}]}, "segments[0].feed (m/s) must be > 0"),
        ({"segments": [{"line": [[0, 0], [1, 0]], "arc": {}}]}, "segments[0] must be a mapping with one of"),
        ({"segments": 3}, "segments must be a list"),
        ({"polyline": [[0, 0], [1, 0]], "segments": []}, "exactly one of"),
        ({"polyline": [[0, 0], [1, 0]], "speed": 1}, "unknown key 'speed'"),
        ({"polyline": [[0, 0], [0, 0]]}, "no segment of non-zero length"),
    ],
)
def test_bad_descriptions_name_the_entry(desc, needle):
    with pytest.raises(PkmError) as e:
        from_description(desc)
    assert needle in str(e.value)


def test_numeric_strings_are_numbers():
    p = from_description({"feed": "1e-2", "polyline": [["0", "0.1"], [0.2, "1E-1"]]})
    assert p.segments[0].feed_m_s == 0.01 and p.segments[0].end == (0.2, 0.1)


def test_messages_are_bounded_for_huge_values():
    big = [list(range(10**5))] * 3
    for desc in ({"polyline": [[0, 0], big]}, {"segments": [{"line": big}]}, {"polyline": "x" * 10**6}):
        with pytest.raises(PkmError) as e:
            from_description(desc)
        assert len(str(e.value)) < 200


def test_segment_count_is_bounded(monkeypatch):
    from pkm.planning import toolpath

    monkeypatch.setattr(toolpath, "MAX_SEGMENTS", 5)
    with pytest.raises(PkmError, match="more than the limit 6"):
        from_description({"polyline": [[i, 0] for i in range(10)]})


def test_sample_refuses_too_many_samples():
    p = from_description([[0, 0], [1, 0]])
    with pytest.raises(PkmError, match=r"would take 1e\+07 samples, more than the limit 1000000"):
        p.sample(1.0, 1e-7)


# -- issue 21: validation, arcs of more than a turn ---------------------------------------------
def test_arc_sweeps_are_not_reduced_modulo_two_pi():
    import math

    from pkm.planning.toolpath import from_description

    r = 0.01
    for end, turns in ((3 * math.pi, 1.5), (4 * math.pi, 2.0), (math.pi, 0.5)):
        p = from_description({"segments": [{"arc": {"center": [0, 0], "radius": r, "start": 0, "end": end}}]})
        assert abs(p.length - 2 * math.pi * r * turns) < 1e-12
    with pytest.raises(PkmError, match="ccw"):
        from_description({"segments": [{"arc": {"center": [0, 0], "radius": r, "start": 0, "end": -7, "ccw": True}}]})


@pytest.mark.parametrize(
    "kw",
    [
        dict(feed_m_s=-1.0),
        dict(feed_m_s=float("nan")),
        dict(start=(0.0, 0.0, 0.0)),
        dict(start=("a", "b")),
        dict(end="xy"),
        dict(kind="spline"),
        dict(ccw="yes"),
    ],
)
def test_segments_are_validated(kw):
    from pkm.planning.toolpath import Segment

    args = dict(kind="line", start=(0.0, 0.0), end=(1.0, 0.0))
    args.update(kw)
    with pytest.raises(PkmError):
        Segment(**args)


@pytest.mark.parametrize("segs", ["abc", None, [1, 2], ({"line": 1},)])
def test_toolpath_needs_segments(segs):
    from pkm.planning.toolpath import ToolPath

    with pytest.raises(PkmError, match="segments"):
        ToolPath(segs)


@pytest.mark.parametrize("m", ["x", 2.5, True, -1, 10**12])
def test_sample_max_samples_is_checked(m):
    from pkm.planning.toolpath import from_description

    p = from_description([[0, 0], [0.01, 0]])
    with pytest.raises(PkmError, match="max_samples"):
        p.sample(0.01, 0.01, max_samples=m)
