"""Task rows by name (pkm.core.task): the one vocabulary of the package."""

import numpy as np
import pytest

from pkm.core.task import AXES, Task, axes_name, axis_indices, parse_axes
from pkm.errors import PkmError


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("xy", ("x", "y")),
        ("xyz", ("x", "y", "z")),
        ("full", ("x", "y", "z", "rx", "ry", "rz")),
        ("x,y,rz", ("x", "y", "rz")),
        ("rz x", ("rz", "x")),
        (" X , RZ ", ("x", "rz")),
        (["z", "rx"], ("z", "rx")),
    ],
)
def test_parse_axes(spec, expected):
    assert parse_axes(spec) == expected


def test_indices_follow_pinocchio_twist_order():
    # linear first (0..2), angular after (3..5), as pin.Motion.vector
    assert axis_indices("x,y,rz") == (0, 1, 5)
    assert axis_indices("full") == (0, 1, 2, 3, 4, 5)
    assert AXES[3:] == ("rx", "ry", "rz")


@pytest.mark.parametrize("bad", ["", " , ", "q", "x,x", "xy,z", 5, None, ["x", 1], b"xy"])
def test_bad_rows_named(bad):
    with pytest.raises(PkmError, match="row"):
        parse_axes(bad)


def test_canonical_names():
    assert axes_name(("x", "y")) == "xy"
    assert axes_name(("x", "y", "rz")) == "x,y,rz"
    assert Task("tool", "table", "x y rz").rows == "x,y,rz"


def test_task_scales_angular_rows_only():
    J = np.arange(6.0).reshape(3, 2)
    t = Task("tool", axes="x,rz,y", length=0.25)
    S = t.scale(J)
    np.testing.assert_array_equal(S[[0, 2]], J[[0, 2]])
    np.testing.assert_array_equal(S[1], 0.25 * J[1])
    Jb = np.stack([J, 2 * J])  # batch (N, n, m)
    np.testing.assert_array_equal(t.scale(Jb)[1, 1], 0.5 * J[1])
    assert Task("tool", axes="xy", length=2.0).scale(J[:2]) is not None
    assert Task("tool", axes="x,y").scale(J) is J


@pytest.mark.parametrize("length", [0, -1, float("nan"), float("inf"), True, "1"])
def test_bad_length(length):
    with pytest.raises(PkmError, match="length"):
        Task("tool", length=length)


@pytest.mark.parametrize(("frame", "reference"), [("", "world"), ("tool", ""), (None, "world"), ("tool", 3)])
def test_bad_frames(frame, reference):
    with pytest.raises(PkmError, match="frame"):
        Task(frame, reference)
