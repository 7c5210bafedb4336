"""Cooperative machining planner: exact paths, actuator limits on the written samples, strategies, refusals."""

import io
import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import pkm
from pkm import PkmError, UnreachableError
from pkm.errors import PkmWarning
from pkm.paper.analytic import forward_c, gammas
from pkm.paper.closed_form import J_op
from pkm.paper.frames import world_to_table
from pkm.planning.optimal import SMOOTHING_TOLERANCE
from pkm.planning.planner import STRATEGIES, plan, plan_all
from pkm.planning.toolpath import from_description, parse_gcode

from .test_toolpath import GCODE

D = pkm.Design()
KW = dict(feed_m_s=0.05, dt=0.05)
CAM = Path(__file__).parent / "data" / "cam"
VMAX, AMAX = np.array([2.0, 2.0, 1.0]), np.array([1.0, 1.0, 1.0])


# -- independent checks ----------------------------------------------------------------------
def rates_and_accelerations(rho, dt):
    """Finite differences of samples, at rest before the first and after the last (written here, not imported)."""
    r = np.vstack([rho[:1], rho, rho[-1:]])
    v = (r[1:] - r[:-1]) / dt
    a = (r[2:] - 2 * r[1:-1] + r[:-2]) / dt**2
    return v, a


def assert_within_limits(t, rho, vmax=VMAX, amax=AMAX):
    dt = t[1] - t[0]
    assert np.allclose(np.diff(t), dt, rtol=0, atol=1e-9)  # uniform
    v, a = rates_and_accelerations(rho, dt)
    assert np.abs(v).max(axis=0) == pytest.approx(np.minimum(np.abs(v).max(axis=0), vmax * (1 + 1e-6)))
    assert np.all(np.abs(v) <= vmax * (1 + 1e-6)), np.abs(v).max(axis=0)
    assert np.all(np.abs(a) <= amax * (1 + 1e-6)), np.abs(a).max(axis=0)


def tool_on_table(rho):
    """Tool point in the table frame (m) from actuator positions, closed-form forward kinematics."""
    C = forward_c(D, rho[:, 0], rho[:, 1])
    return world_to_table(D, C, rho[:, 2])


def dist_to_polyline(q, pts):
    pts = np.asarray(pts, float)
    best = np.full(len(q), np.inf)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        u = np.clip(((q - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
        best = np.minimum(best, np.linalg.norm(q - (a + u[:, None] * (b - a)), axis=1))
    return best


def dist_to_arc(q, c, r, a0, a1):
    """Distance to the arc of centre c, radius r, from angle a0 to a1 (rad, a0 < a1)."""
    d = q - c
    ang = np.arctan2(d[:, 1], d[:, 0])
    ang = np.where(ang < a0 - 1e-9, ang + 2 * np.pi, ang)
    on = (ang >= a0 - 1e-9) & (ang <= a1 + 1e-9)
    ends = np.minimum(
        np.linalg.norm(q - (c + r * np.array([np.cos(a0), np.sin(a0)])), axis=1),
        np.linalg.norm(q - (c + r * np.array([np.cos(a1), np.sin(a1)])), axis=1),
    )
    return np.where(on, np.abs(np.linalg.norm(d, axis=1) - r), ends)


def dist_to_contour(q):
    """The GCODE / fanuc_contour.nc part, geometry written by hand (m)."""
    return np.minimum.reduce(
        [
            dist_to_polyline(q, [[0, 0], [-0.1, 0.2], [0.1, 0.2]]),
            dist_to_arc(q, np.array([0.1, 0.1]), 0.1, 0.0, np.pi / 2),
            dist_to_polyline(q, [[0.2, 0.1], [0.2, -0.1]]),
            dist_to_arc(q, np.array([0.2, -0.2]), 0.1, np.pi / 2, np.pi),
            dist_to_polyline(q, [[0.1, -0.2], [-0.1, -0.2]]),
        ]
    )


# -- fixtures ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def long_line():
    """A straight line along the table axis longer than W_o's diameter."""
    from pkm.reproduction.workspace import workspace

    w = workspace(D, 0.02)
    b = w.W_o.boundary()
    diam = max(np.linalg.norm(b - p, axis=1).max() for p in b[:: max(1, len(b) // 400)])
    length = diam + 0.15
    return from_description({"polyline": [[0.0, -1.4], [0.0, -1.4 + length]]}), diam, length


@pytest.fixture(scope="module")
def all_plans(long_line):
    return plan_all(D, long_line[0], **KW)


# -- exactness and limits ------------------------------------------------------------------------
def test_forward_kinematics_of_every_plan_reproduces_the_path(all_plans, long_line):
    robot = pkm.load("assisted_pkm")
    done = 0
    for p in all_plans.values():
        if isinstance(p, Exception):
            continue
        assert np.abs(tool_on_table(p.rho) - p.points).max() <= 1e-6
        assert np.abs(p.points[:, 0]).max() <= 1e-12  # on the line x = 0 of the table
        seed = None
        for k in range(0, p.t.size, 23):
            q = robot.forward(p.rho[k], seed=seed)
            seed = q
            assert np.linalg.norm(robot.frame_position(q, "tool", "table")[:2] - p.points[k]) <= 1e-6
        done += 1
    assert done >= 3


def test_limits_respected_at_every_sample(all_plans):
    from pkm.planning.planner import velocity_limits

    lims = np.array(D.rho_limits)
    assert velocity_limits(D).tolist() == [2.0, 2.0, 1.0]  # as written in the URDF
    # the line is longer than W_o: only the fixed table fails; the test checks the other three
    planned = sorted(k for k, p in all_plans.items() if not isinstance(p, Exception))
    assert planned == sorted(set(all_plans) - {"fixed"}) and len(planned) == 3, planned
    for p in all_plans.values():
        if isinstance(p, Exception):
            continue
        assert np.all(p.rho >= lims[:, 0] - 1e-12) and np.all(p.rho <= lims[:, 1] + 1e-12)
        assert_within_limits(p.t, p.rho)
        assert np.all(p.kappa_op >= 1.0) and np.all(p.kappa_op <= 100.0)
        v, a = rates_and_accelerations(p.rho, p.t[1] - p.t[0])
        assert p.summary["peak_speed_m_s"] == pytest.approx(np.abs(v).max(axis=0).tolist())
        assert p.summary["peak_acceleration_m_s2"] == pytest.approx(np.abs(a).max(axis=0).tolist())


def test_long_line_needs_the_table(long_line, all_plans):
    path, diam, length = long_line
    assert length > diam
    assert isinstance(all_plans["fixed"], UnreachableError)
    assert "sample" in str(all_plans["fixed"])
    assert not isinstance(all_plans["optimal"], Exception)
    assert all_plans["optimal"].summary["table_travel_m"] > 0.1


def test_optimal_is_no_worse_than_the_others(all_plans):
    best = all_plans["optimal"].summary["kappa_op_max"]
    for s, p in all_plans.items():
        if not isinstance(p, Exception):
            assert best <= p.summary["kappa_op_max"] * (1 + SMOOTHING_TOLERANCE) + 1e-9, s


def test_smoothing_keeps_kappa_bounded_and_rates_smooth():
    p = plan(D, parse_gcode(GCODE), "optimal", feed_m_s=0.05, dt=0.05)
    m = p.summary
    assert m["kappa_op_max"] <= m["kappa_op_max_before_smoothing"] * (1 + SMOOTHING_TOLERANCE)
    assert m["kappa_op_max"] <= 100 and m["smoothing_m"] > 0
    # kappa_op recomputed from the closed-form J_op at every sample
    C = forward_c(D, p.rho[:, 0], p.rho[:, 1])
    s = np.linalg.svd(J_op(D.gamma1, *gammas(D, p.rho[:, 0], p.rho[:, 1], C)), compute_uv=False)
    assert (s[:, 0] / s[:, 1]).max() == pytest.approx(m["kappa_op_max"], rel=1e-9)
    # no staircase: the table rate never jumps by more than amax * dt between samples
    v, _ = rates_and_accelerations(p.rho, 0.05)
    assert np.abs(np.diff(v[:, 2])).max() <= 1.0 * 0.05 * (1 + 1e-6)


def test_feed_slowed_at_corners_and_ends():
    pts = [[0.0, 0.3], [0.2, 0.3], [0.2, 0.5], [0.0, 0.5]]
    feed = 0.1
    p = plan(D, from_description({"polyline": pts}), "fixed", feed_m_s=feed, dt=0.01, amax=0.5)
    assert_within_limits(p.t, p.rho, amax=np.full(3, 0.5))
    speed = np.linalg.norm(np.diff(p.points, axis=0), axis=1) / 0.01
    assert speed.max() <= feed * (1 + 1e-9) and speed.max() >= 0.99 * feed  # full feed on the straights
    assert speed[0] <= 0.5 * 0.01 * 1.01 and speed[-1] <= 0.5 * 0.01 * 1.01  # from and to rest
    for corner in ([0.2, 0.3], [0.2, 0.5]):
        k = int(np.argmin(np.linalg.norm(p.points - corner, axis=1)))
        assert np.linalg.norm(p.points[k] - corner) < 1e-3
        assert speed[max(0, k - 1) : k + 1].max() < 0.5 * feed  # slowed at the corner
    assert p.summary["duration_s"] > p.summary["nominal_duration_s"]


@pytest.mark.parametrize(
    "pts",
    [
        [[0.0, 0.3], [0.2, 0.3], [0.0, 0.3]],  # straight back: every actuator reverses
        [[0.0, 0.3], [0.0, 0.5], [0.01, 0.3]],  # nearly back
    ],
)
@pytest.mark.parametrize("feed, dt", [(0.25, 0.05), (0.1, 0.01)])
def test_a_path_that_turns_back_stops_within_the_limits(pts, feed, dt):
    # the mean of the slopes on either side of the turn nearly vanishes there: the deceleration
    # into it must still be bounded (examples/part.nc: a G0 down the table, then a cut back up)
    p = plan(D, from_description({"polyline": pts}), "fixed", feed_m_s=feed, dt=dt)
    assert_within_limits(p.t, p.rho)
    assert np.abs(tool_on_table(p.rho) - p.points).max() <= 1e-6
    speed = np.linalg.norm(np.diff(p.points, axis=0), axis=1) / dt
    k = int(np.argmin(np.linalg.norm(p.points - pts[1], axis=1)))
    assert np.linalg.norm(p.points[k] - pts[1]) < 1e-3 and speed[k - 1 : k + 1].max() < 0.2 * feed  # slowed
    assert speed.max() >= 0.99 * feed  # the full feed elsewhere


def test_tight_velocity_limits_slow_the_feed():
    path = from_description({"polyline": [[0.0, 0.3], [0.2, 0.3]]})
    p = plan(D, path, "fixed", feed_m_s=0.5, dt=0.01, vmax=[0.05, 0.05, 0.05])
    assert_within_limits(p.t, p.rho, vmax=np.full(3, 0.05))
    assert max(p.summary["peak_speed_m_s"]) >= 0.04  # uses the limit, not a crawl
    assert p.summary["duration_s"] > 2 * p.summary["nominal_duration_s"]


def test_a_path_inside_W_o_works_with_the_table_fixed():
    path = from_description({"polyline": [[0.0, 0.3], [0.2, 0.4], [0.0, 0.5]]})
    p = plan(D, path, "fixed", **KW)
    assert np.all(p.rho[:, 2] == 0.0) and p.summary["table_travel_m"] == 0.0
    from pkm.reproduction.error_study import error_study

    k = 30
    C = forward_c(D, p.rho[k, 0], p.rho[k, 1])
    J = J_op(D.gamma1, *gammas(D, p.rho[k, 0], p.rho[k, 1], C))
    assert error_study(J, n_alpha=3601).ratio.max() <= p.summary["worst_error_amplification"] + 1e-9


@pytest.mark.parametrize("name", ["fanuc_contour.nc", "inch_pocket.nc", "mm_circles.nc"])
def test_cam_files_plan_within_limits(name):
    with pytest.warns(PkmWarning, match="Z word"):
        path = parse_gcode((CAM / name).read_text())
    p = plan(D, path, "optimal", feed_m_s=0.02, dt=0.05)
    assert_within_limits(p.t, p.rho)
    assert np.abs(tool_on_table(p.rho) - p.points).max() <= 1e-6
    if name == "fanuc_contour.nc":
        assert dist_to_contour(tool_on_table(p.rho)).max() <= 1e-6


def test_unreachable_path_names_the_first_sample():
    path = from_description({"polyline": [[0.0, 0.3], [5.0, 0.3]]})
    for s in STRATEGIES:
        with pytest.raises(UnreachableError, match="sample"):
            plan(D, path, s, **KW)


@pytest.mark.parametrize(
    "kw, needle",
    [
        (dict(strategy="magic"), "strategy must be one of"),
        (dict(vmax=[1, -1, 1]), "vmax must be"),
        (dict(vmax=[1, 1]), "vmax must be"),
        (dict(amax=0), "amax must be"),
        (dict(amax=[1, float("nan"), 1]), "amax must be"),
        (dict(levels=-3), "levels must be an integer in [3, 20001]"),
        (dict(levels=2.5), "levels must be an integer"),
        (dict(levels=10, strategy="fixed"), "levels applies only to the optimal strategy"),
        (dict(rho3_start=float("nan")), "rho3_start does not apply to the optimal strategy"),
        (dict(rho3_start=0.1), "rho3_start does not apply to the optimal strategy"),
        (dict(rho3_start=float("nan"), strategy="fixed"), "rho3_start must be a finite number"),
        (dict(rho3_start=5.0, strategy="least_norm"), "outside the table's limits"),
        (dict(gain=0.1, strategy="fixed"), "gain applies only to the gradient strategy"),
        (dict(gain=float("inf"), strategy="gradient"), "gain must be"),
        (dict(dt=float("nan")), "dt must be a positive"),
        (dict(dt=0), "dt must be a positive"),
        (dict(feed_m_s=-1), "feed_m_s must be a positive"),
        (dict(feed_m_s="fast"), "feed_m_s must be a positive"),
        (dict(kappa_max=float("nan")), "kappa_max must be"),
        (dict(feed_m_s=10**400), "feed_m_s must be a positive"),
        (dict(feed_m_s=None), "feed_m_s must be a positive"),
        (dict(dt=10**400), "dt must be a positive"),
        (dict(kappa_max=10**400), "kappa_max must be"),
        (dict(rho3_start=10**400, strategy="fixed"), "rho3_start must be a finite number"),
        (dict(gain=10**400, strategy="gradient"), "gain must be"),
        (dict(vmax=10**400), "vmax must be"),
        (dict(vmax=["1", "1", "1"]), "vmax must be"),
        (dict(amax=[True, True, True]), "amax must be"),
        (dict(dt=1e-7), "more than the limit 1000000"),
        (dict(feed_m_s=1e-9), "more than the limit 1000000"),
    ],
)
def test_bad_arguments(kw, needle):
    path = from_description([[0.0, 0.3], [0.1, 0.3]])
    kw = dict(kw)
    strategy = kw.pop("strategy", "optimal")
    with pytest.raises(PkmError) as e:
        plan(D, path, strategy, **kw)
    assert needle in str(e.value) and len(str(e.value)) < 300


def test_sample_count_refused_before_planning():
    path = from_description([[0.0, 0.3], [0.1, 0.3]])
    with pytest.raises(PkmError, match=r"would take at least 4e\+06 samples .* more than the limit"):
        plan(D, path, "optimal", feed_m_s=0.05, dt=5e-7)


def test_other_bad_inputs():
    path = from_description([[0.0, 0.3], [0.1, 0.3]])
    with pytest.raises(PkmError, match="needs the table"):
        plan(pkm.Design(table=False), path)
    with pytest.raises(PkmError, match="path must be a ToolPath"):
        plan(D, [[0, 0.3], [0.1, 0.3]])
    with pytest.warns(DeprecationWarning, match="feed_m_s"):
        p = plan(D, path, "fixed", feed=0.05)
    assert p.summary["feed_m_s"] == 0.05
    for bad in (None, 10**400, "fast"):  # the deprecated name is checked as feed_m_s is
        with pytest.warns(DeprecationWarning), pytest.raises(PkmError, match="feed must be a positive"):
            plan(D, path, "fixed", feed=bad)
    # None is the documented default of levels (801), gain (0.05) and rapid_m_s (5 x feed)
    assert plan(D, path, "optimal", levels=None).summary["levels"] == 801


# -- command line ----------------------------------------------------------------------------------
def _run(args, capsys):
    from pkm.cli.main import main

    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_cli_writes_plans_within_limits(tmp_path, capsys):
    out = tmp_path / "o"
    code, stdout, err = _run(
        ["plan", CAM / "fanuc_contour.nc", "--strategy", "all", "--no-animation", "--out", out], capsys
    )
    assert code == 0, err
    assert "ignored 4 Z word(s)" in stdout
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "summary.md", "kappa_vs_time.png"} | {f"plan_{s}.csv" for s in STRATEGIES} <= names
    summary = json.loads((out / "summary.json").read_text())
    for s in STRATEGIES:
        f = out / f"plan_{s}.csv"
        header = f.read_text().splitlines()[0]
        assert header == "t,rho1,rho2,rho3,rho1_dot,rho2_dot,rho3_dot"
        data = np.loadtxt(f, delimiter=",", skiprows=1)
        t, rho = data[:, 0], data[:, 1:4]
        assert_within_limits(t, rho)
        assert dist_to_contour(tool_on_table(rho)).max() <= 1e-6  # FK of the written samples is on the part
        assert np.all(np.abs(data[:, 4:7]) <= VMAX * (1 + 1e-6))
        assert summary["plans"][s]["samples"] == t.size
    times = [line.split(",", 1)[0] for line in (out / "plan_optimal.csv").read_text().splitlines()[1:]]
    assert times[:4] == ["0", "0.05", "0.1", "0.15"] and all(len(x) <= 8 for x in times)  # written cleanly
    assert summary["plans"]["optimal"]["dt_s"] == 0.05 and len(repr(summary["plans"]["optimal"]["duration_s"])) <= 8
    assert "before smoothing" in stdout and "kappa_op_max_before_smoothing" in summary["plans"]["optimal"]


def test_plan_without_the_viewer(tmp_path, capsys, monkeypatch):
    src = tmp_path / "line.json"
    src.write_text('{"polyline": [[0.0, 0.3], [0.1, 0.3]]}')
    monkeypatch.setitem(sys.modules, "meshcat", None)  # import meshcat fails as on a plain install
    code, stdout, err = _run(["plan", src, "--strategy", "fixed", "--out", tmp_path / "o"], capsys)
    assert code == 0, err
    assert stdout.count("pip install 'pkm-kinematics[viz]'") == 1
    names = {p.name for p in (tmp_path / "o").iterdir()}
    assert "plan_fixed.csv" in names and "summary.json" in names and not any(n.startswith("animation") for n in names)


def test_plan_when_the_animation_plugin_does_not_import(tmp_path, capsys, monkeypatch):
    from pkm.planning import plan_output

    class EP:
        def load(self):
            raise ImportError("No module named 'meshcat'")

    monkeypatch.setattr(plan_output, "entry_points", lambda group: [EP()])
    src = tmp_path / "line.json"
    src.write_text('{"polyline": [[0.0, 0.3], [0.1, 0.3]]}')
    code, stdout, err = _run(["plan", src, "--strategy", "fixed", "--out", tmp_path / "o"], capsys)
    assert code == 0, err
    assert stdout.count("pkm-kinematics[viz]") == 1 and (tmp_path / "o" / "plan_fixed.csv").exists()
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        p = plan(D, from_description([[0.0, 0.3], [0.1, 0.3]]), "fixed")
        plan_output.write_plans({"fixed": p}, {}, tmp_path / "api", design=D)
    assert any(issubclass(x.category, PkmWarning) and "pkm-kinematics[viz]" in str(x.message) for x in w)


def test_plan_cli_json_and_force(tmp_path, capsys):
    src = tmp_path / "line.yaml"
    src.write_text("feed: 1e-2\npolyline: [[0.0, 0.3], [0.1, 0.3]]\n")
    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text("mine")
    args = ["plan", src, "--strategy", "fixed", "--no-animation", "--json", "--out", out]
    code, stdout, err = _run(args, capsys)
    error = json.loads(stdout)  # --json: the error is one JSON object on stdout
    assert code == 2 and err == "" and error["type"] == "PkmError", (stdout, err)
    assert "summary.json" in error["error"] and "--force" in error["error"]
    assert (out / "summary.json").read_text() == "mine" and sorted(p.name for p in out.iterdir()) == ["summary.json"]
    code, stdout, err = _run(args + ["--force"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["plans"]["fixed"]["samples"] > 10 and "plan_fixed.csv" in doc["files"]
    assert doc["plans"]["fixed"]["feed_m_s"] == pytest.approx(1200 / 60000)  # --feed default, mm/min
    assert (out / "summary.json").read_text() != "mine"
    # the files are now the command's own (manifest .pkm-outputs.json): a re-run replaces them without --force
    (out / "plan_fixed.csv").unlink()
    code, stdout, err = _run([a if a != "fixed" else "least_norm" for a in args], capsys)
    assert code == 0, stdout + err
    assert {"summary.json", "plan_least_norm.csv"} <= {p.name for p in out.iterdir()}
    assert json.loads((out / "summary.json").read_text())["plans"].keys() == {"least_norm"}
    # ... but not a file the user changed since
    (out / "summary.md").write_text("my notes")
    code, stdout, err = _run(args, capsys)
    assert code == 2 and "summary.md" in json.loads(stdout)["error"]
    assert (out / "summary.md").read_text() == "my notes"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--strategy", "fixed"], "fixed: sample"),
        (["--feed", "-5"], "--feed must be > 0"),
        (["--gamma1", "95"], "gamma1"),
        (["--rho3-start", "nan"], "--rho3-start does not apply to --strategy optimal"),
        (["--strategy", "all", "--rho3-start", "0.1"], "--rho3-start does not apply to --strategy all"),
        (["--strategy", "fixed", "--levels", "11"], "--levels applies only to --strategy optimal"),
        (["--levels", "-3"], "levels must be an integer"),
        (["--vmax", "1", "2"], "--vmax takes one value"),
        (["--amax", "0"], "amax must be"),
        (["--dt", "1e-5"], "more than the limit 1000000"),
        (["--feed", "1e-6"], "more than the limit 1000000"),
        (["--feed=--"], "argument --feed: expected one argument"),
        (["--dt=--"], "argument --dt: expected one argument"),
    ],
)
def test_plan_cli_errors(tmp_path, capsys, args, needle):
    src = tmp_path / "line.json"
    src.write_text('{"polyline": [[0.0, -1.2], [0.0, 1.0]]}')
    out = tmp_path / "o"
    code, stdout, err = _run(["plan", src, *args, "--out", out], capsys)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("out", ["", "  "])
def test_plan_cli_refuses_an_empty_out(tmp_path, capsys, monkeypatch, out):
    src = tmp_path / "line.json"
    src.write_text('{"polyline": [[0.0, 0.3], [0.01, 0.3]]}')
    monkeypatch.chdir(tmp_path)  # "" must not mean the current folder
    code, stdout, err = _run(["plan", src, "--strategy", "fixed", "--no-animation", "--out", out], capsys)
    assert code == 2 and "--out must name a folder" in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["line.json"]
    p = plan(D, from_description([[0.0, 0.3], [0.01, 0.3]]), "fixed")
    from pkm.planning.plan_output import write_plans

    with pytest.raises(PkmError, match="non-empty path"):
        write_plans({"fixed": p}, {}, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["line.json"]


def test_plan_cli_subprocess_bad_gcode(tmp_path):
    src = tmp_path / "bad.nc"
    src.write_text("G1 X1 F100\nG81 X1 Y1 Z-2 R1\n")
    r = subprocess.run(
        [sys.executable, "-m", "pkm.cli", "plan", str(src), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "line 2: unsupported word 'G81'" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


def test_plan_cli_with_animation(tmp_path):
    pytest.importorskip("meshcat")
    src = tmp_path / "line.json"
    src.write_text('{"polyline": [[0.0, 0.3], [0.05, 0.3]]}')
    out = tmp_path / "o"
    r = subprocess.run(
        [sys.executable, "-m", "pkm.cli", "plan", str(src), "--strategy", "fixed", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert (out / "animation_fixed.html").exists() and "pkm-kinematics[viz]" not in r.stdout
    assert math.isfinite(json.loads((out / "summary.json").read_text())["plans"]["fixed"]["duration_s"])


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_on_long_plans(capsys, monkeypatch):
    path = parse_gcode(GCODE)
    plan(D, path, "optimal", feed_m_s=0.05, dt=0.05, progress=True)
    assert capsys.readouterr().err == ""  # stderr is not a terminal here: no bar
    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    plan(D, path, "optimal", feed_m_s=0.05, dt=0.05, progress=True)
    text = tty.getvalue()
    assert "10/10" in text and "100%" in text and "optimal: station" in text and text.endswith("\n")
    tty.seek(0)
    tty.truncate()
    plan(D, path, "optimal", feed_m_s=0.05, dt=0.05)  # progress=False: nothing
    plan(D, from_description([[0.0, 0.3], [0.01, 0.3]]), "optimal", progress=True)  # short: no bar
    assert tty.getvalue() == ""


def test_plan_cli_amax_is_applied_to_every_written_plan(tmp_path, capsys):
    """--amax lowers the acceleration limit of every written plan (checked here by finite differences of
    the CSV samples), which the default 1 m/s^2 plan of the same path exceeds, so the plan takes longer."""
    src = tmp_path / "corner.json"
    src.write_text('{"polyline": [[0.0, 0.3], [0.2, 0.3], [0.2, 0.5]]}')
    amax = np.full(3, 0.05)
    rows = {}
    for name, extra in (("default", []), ("slow", ["--amax", "0.05"])):
        out = tmp_path / name
        args = ["plan", src, "--strategy", "all", "--dt", "0.01", "--feed", "6000", "--no-animation", "--out", out]
        code, _, err = _run(args + extra, capsys)
        assert code == 0, err
        failures = json.loads((out / "summary.json").read_text())["failures"]
        rows[name] = {
            s: np.loadtxt(out / f"plan_{s}.csv", delimiter=",", skiprows=1) for s in STRATEGIES if s not in failures
        }
        # a strategy that cannot stay within the limits is not written, and says which limit
        assert all("exceeds its limit" in why and not (out / f"plan_{s}.csv").exists() for s, why in failures.items())
    assert set(rows["default"]) == set(STRATEGIES) and {"fixed", "least_norm", "optimal"} <= set(rows["slow"])
    for s in rows["slow"]:
        d, slow = rows["default"][s], rows["slow"][s]
        assert_within_limits(slow[:, 0], slow[:, 1:4], amax=amax)
        _, a = rates_and_accelerations(d[:, 1:4], d[1, 0] - d[0, 0])
        assert np.abs(a).max() > 2 * amax[0]  # the limit binds: ignoring --amax would fail above
        assert slow[-1, 0] > d[-1, 0]


# -- issue 21: tiny paths plan (node spacing adapted to the path's length) -----------------------
@pytest.mark.parametrize(
    "desc",
    [
        {"polyline": [[0.0, 0.0], [0.001, 0.0]]},  # 1 mm
        {"polyline": [[0.0, 0.0], [0.0008, 0.0]]},  # 0.8 mm
        {"segments": [{"circle": {"center": [0.0, 0.0], "radius": 0.00015}}]},  # a 0.3 mm circle
    ],
)
@pytest.mark.parametrize("strategy", ["fixed", "least_norm"])
def test_tiny_paths_plan_and_end_where_they_should(desc, strategy):
    from pkm.planning.toolpath import from_description

    path = from_description(desc)
    p = pkm.planning.planner.plan(pkm.Design(), path, strategy, feed_m_s=0.01)
    assert p.t.size >= 3 and p.t[-1] > 0
    end = path.segments[-1].end
    np.testing.assert_allclose(p.points[-1] if hasattr(p, "points") else end, end, atol=1e-12)
    # the duration is at least the path's length at the feed
    assert p.t[-1] >= path.length / 0.01 - 1e-9


def test_a_one_millimetre_g_code_move_plans_on_the_command_line(tmp_path):
    (tmp_path / "p.nc").write_text("G1 X1 F600\n")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pkm.cli",
            "plan",
            str(tmp_path / "p.nc"),
            "--strategy",
            "fixed",
            "--no-animation",
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())
