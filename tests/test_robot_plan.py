"""``plan PATH --robot ROBOT`` / pkm.planning.plan_robot: a five-bar and the biglide of examples/ follow
a G-code circle and square with their task frame: every sample on the path (the analytic forward
kinematics of the planned actuator values, within 1e-6 m of the circle or the square), every joint
rate within the velocity limit its URDF gives (read from the XML here), the actuators' accelerations
within --amax."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import pkm
from pkm.describe.fivebar import FiveBar
from pkm.planning.gcode import parse_gcode
from pkm.planning.robot_plan import plan_robot
from pkm.planning.robot_plan_output import read_robot_plan_csv

ROOT = Path(__file__).resolve().parents[1]
BIGLIDE = ROOT / "examples" / "biglide.urdf"
FIVEBAR = ROOT / "urdf" / "fivebar.urdf"
R = 0.02  # m
CIRCLE = f"G21 G90 G17\nG0 X{R * 1000:g} Y0\nG3 X{R * 1000:g} Y0 I{-R * 1000:g} J0 F1200\nG0 X0 Y0\n"
SQUARE = "G21 G90\nG0 X-20 Y-20\nG1 X20 Y-20 F1200\nG1 X20 Y20\nG1 X-20 Y20\nG1 X-20 Y-20\n"


def _biglide():
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import biglide
    finally:
        sys.path.pop(0)
    return biglide


def urdf_velocity_limits(path: Path) -> dict:
    """Joint name -> <limit velocity> of a URDF (its own XML, not Pinocchio's model)."""
    out = {}
    for j in ET.parse(path).getroot().iter("joint"):
        lim = j.find("limit")
        if lim is not None and j.get("type") != "fixed":
            out[j.get("name")] = float(lim.get("velocity"))
    return out


def analytic_points(name: str, values: np.ndarray, mode: int | None = None) -> np.ndarray:
    """Tool points (n, 2) of the planned actuator values from the robot's own analytic model."""
    if name == "biglide":
        b = _biglide()
        return np.array([b.analytic_tool(*v) for v in values])
    fb = FiveBar()
    return np.array([fb.forward(*v, mode=mode) for v in values])


def _to_segment(rel: np.ndarray, a, b) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    u = np.clip((rel - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    return np.linalg.norm(rel - (a + u[:, None] * (b - a)), axis=1)


def _distance_to_path(kind: str, rel: np.ndarray) -> np.ndarray:
    """Distance (m) of points relative to the path's zero from the programmed path: the rapid
    lead-in from the zero to the start, then the circle (radius R about the zero) or the
    square's outline (half side 0.02 m)."""
    a = 0.02
    if kind == "circle":
        return np.minimum(np.abs(np.linalg.norm(rel, axis=1) - R), _to_segment(rel, (0, 0), (R, 0)))
    corners = [(-a, -a), (a, -a), (a, a), (-a, a), (-a, -a)]
    d = _to_segment(rel, (0, 0), corners[0])
    for p, q in zip(corners[:-1], corners[1:], strict=True):
        d = np.minimum(d, _to_segment(rel, p, q))
    return d


def _check(name: str, urdf: Path, kind: str, plan, amax: float) -> None:
    robot = pkm.load(urdf)
    home = robot.frame_position(robot.home, "tool", "world")[:2]
    mode = None
    if name == "fivebar":  # the assembly mode the plan starts in (home's), kept to the end
        p0 = analytic_points(name, plan.values[:1], +1)[0]
        mode = 1 if np.linalg.norm(p0 - (home + plan.points[0])) < 1e-6 else -1
    pts = analytic_points(name, plan.values, mode)
    # every sample where the plan says it is, and on the geometric path
    np.testing.assert_allclose(pts, home + plan.points, atol=1e-9)
    rel = pts - home
    assert _distance_to_path(kind, rel).max() <= 1e-6
    # the whole path is covered: the circle's angles, the square's corners
    if kind == "circle":
        ang = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
        assert np.ptp(ang) > 2 * math.pi - 0.05
    else:
        for c in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            assert np.min(np.linalg.norm(rel - 0.02 * np.array(c), axis=1)) < 1e-3  # a sample near each corner
    # every joint's rate within the URDF's velocity limit; the actuators' accelerations within amax
    limits = urdf_velocity_limits(urdf)
    dt = plan.summary["dt_s"]
    x = plan.q[:, plan.columns]
    padded = np.concatenate([x[:1], x, x[-1:]])
    v = np.diff(padded, axis=0) / dt
    acc = np.diff(v, axis=0) / dt
    assert set(plan.joints) == set(limits)
    for i, n in enumerate(plan.joints):
        assert np.abs(v[:, i]).max() <= limits[n] * (1 + 1e-9), (n, np.abs(v[:, i]).max(), limits[n])
    na = len(robot.actuated)
    assert np.abs(acc[:, :na]).max() <= amax * (1 + 1e-9)


@pytest.mark.parametrize("kind, text", [("circle", CIRCLE), ("square", SQUARE)])
@pytest.mark.parametrize("name, urdf", [("biglide", BIGLIDE), ("fivebar", FIVEBAR)])
def test_follows_the_path_within_the_urdf_limits(name, urdf, kind, text):
    robot = pkm.load(urdf)
    path = parse_gcode(text)
    # at the default limits, and fast enough that the velocity limits bind (high acceleration)
    for feed, amax in ((0.02, 1.0), (2.0, 2000.0)):
        plan = plan_robot(robot, path, feed_m_s=feed, rapid_m_s=feed, amax=amax, dt=0.002 if feed > 1 else 0.05)
        assert plan.summary["path_error_max"] <= 1e-9
        _check(name, urdf, kind, plan, amax)
        if feed > 1:  # a joint at its velocity limit somewhere: the limits are what set the timing
            limits = urdf_velocity_limits(urdf)
            ratio = max(p / limits[n] for p, n in zip(plan.summary["peak_rate"], plan.joints, strict=True))
            assert 0.5 < ratio <= 1 + 1e-9, ratio


def test_cli_writes_the_plan_and_its_csv_holds_the_limits(tmp_path):
    (tmp_path / "square.nc").write_text(SQUARE)
    r = subprocess.run(
        [sys.executable, "-m", "pkm.cli", "plan", "square.nc", "--robot", str(BIGLIDE), "--frame", "tool"]
        + ["--out", "out", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert set(doc["files"]) == {
        "plan.csv",
        "summary.json",
        "summary.md",
        "joints.png",
        "kappa_vs_time.png",
        "path.png",
    }
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["frame"] == "tool" and summary["rows"] == "xy" and summary["amax"] == [1.0, 1.0]
    names, t, x = read_robot_plan_csv(tmp_path / "out" / "plan.csv")
    assert names == ["rho1", "rho2", "a1", "a2"]
    pts = analytic_points("biglide", x[:, :2])
    robot = pkm.load(BIGLIDE)
    home = robot.frame_position(robot.home, "tool", "world")[:2]
    assert _distance_to_path("square", pts - home).max() <= 1e-6
    limits = urdf_velocity_limits(BIGLIDE)
    v = np.diff(x, axis=0) / np.diff(t)[:, None]
    assert all(np.abs(v[:, i]).max() <= limits[n] * (1 + 1e-6) for i, n in enumerate(names))


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--strategy", "fixed"], "--strategy apply to the paper's machine"),
        (["--rows", "x"], "needs rows x and y"),
        (["--frame", "nope"], "unknown frame 'nope'"),
        (["--origin", "0", "0", "0"], "origin must give 2"),
        (["--origin", "2.0", "0.4"], "path point 0"),
    ],
)
def test_bad_input_one_line_nothing_written(tmp_path, args, needle):
    (tmp_path / "c.nc").write_text(CIRCLE)
    r = subprocess.run(
        [sys.executable, "-m", "pkm.cli", "plan", "c.nc", "--robot", str(BIGLIDE), *args, "--out", "o"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_a_delta_follows_the_circle_in_its_horizontal_plane(tmp_path):
    """The Delta of tests/parallel_fixtures.py (rows x, y, z): the circle at home's height, every
    sample's analytic forward kinematics on it, the motors within their URDF limits."""
    from . import parallel_fixtures as pf

    robot = pf.delta_robot(tmp_path)
    plan = plan_robot(robot, parse_gcode(CIRCLE), feed_m_s=0.05)
    assert plan.summary["rows"] == "xyz"
    p_home = pf.delta_fk(robot.actuated_values(robot.home))
    P = np.array([pf.delta_fk(v) for v in plan.values])
    np.testing.assert_allclose(P[:, 2], p_home[2], atol=1e-9)
    rel = P[:, :2] - p_home[:2]
    assert _distance_to_path("circle", rel).max() <= 1e-6
    assert np.ptp(np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))) > 2 * math.pi - 0.05
    dt = plan.summary["dt_s"]
    v = np.abs(np.diff(plan.values, axis=0)) / dt
    lim = urdf_velocity_limits(tmp_path / "delta.urdf")
    limits = np.array([lim[n] for n in robot.actuated])
    assert np.all(v.max(axis=0) <= limits * (1 + 1e-9))
