"""Cooperative machining planner: exact paths, limits, strategies compared, refusals."""

import json
import subprocess
import sys

import numpy as np
import pytest

import pkm
from pkm import PkmError, UnreachableError
from pkm.planning.planner import STRATEGIES, plan, plan_all
from pkm.planning.toolpath import from_description, parse_gcode

from .test_toolpath import GCODE

D = pkm.Design()
KW = dict(feed=0.05, dt=0.05)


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


def test_forward_kinematics_of_every_plan_reproduces_the_path(all_plans):
    robot = pkm.load("assisted_pkm")
    done = 0
    for s, p in all_plans.items():
        if isinstance(p, Exception):
            continue
        seed = None
        for k in range(0, p.t.size, 7):
            q = robot.forward(p.rho[k], seed=seed)
            seed = q
            assert np.linalg.norm(robot.frame_position(q, "tool", "table")[:2] - p.points[k]) <= 1e-6
        done += 1
    assert done >= 3


def test_limits_respected_at_every_sample(all_plans):
    from pkm.planning.planner import velocity_limits

    lims = np.array(D.rho_limits)
    vmax = velocity_limits(D)
    assert vmax.tolist() == [2.0, 2.0, 1.0]  # as written in the URDF
    for p in all_plans.values():
        if isinstance(p, Exception):
            continue
        assert np.all(p.rho >= lims[:, 0] - 1e-12) and np.all(p.rho <= lims[:, 1] + 1e-12)
        assert np.all(np.abs(p.rho_dot) <= vmax + 1e-9)
        assert np.all(p.kappa_op >= 1.0) and np.all(p.kappa_op <= 100.0)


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
            assert best <= p.summary["kappa_op_max"] + 1e-9, s


def test_a_path_inside_W_o_works_with_the_table_fixed():
    path = from_description({"polyline": [[0.0, 0.3], [0.2, 0.4], [0.0, 0.5]]})
    p = plan(D, path, "fixed", **KW)
    assert np.all(p.rho[:, 2] == 0.0) and p.summary["table_travel_m"] == 0.0
    # the summary's error amplification matches the section 8 study at a sample
    from pkm.paper.analytic import forward_c, gammas
    from pkm.paper.closed_form import J_op
    from pkm.reproduction.error_study import error_study

    k = 3
    C = forward_c(D, p.rho[k, 0], p.rho[k, 1])
    J = J_op(D.gamma1, *gammas(D, p.rho[k, 0], p.rho[k, 1], C))
    assert error_study(J, n_alpha=3601).ratio.max() <= p.summary["worst_error_amplification"] + 1e-9


def test_gcode_part_plans():
    p = plan(D, parse_gcode(GCODE), "optimal", feed=0.05, dt=0.05)
    assert p.summary["samples"] > 10


def test_unreachable_path_names_the_first_sample():
    path = from_description({"polyline": [[0.0, 0.3], [5.0, 0.3]]})
    for s in STRATEGIES:
        with pytest.raises(UnreachableError, match="sample"):
            plan(D, path, s, **KW)


def test_bad_arguments():
    path = from_description([[0.0, 0.3], [0.1, 0.3]])
    with pytest.raises(PkmError):
        plan(D, path, "magic")
    with pytest.raises(PkmError):
        plan(D, path, vmax=[1, -1, 1])
    with pytest.raises(PkmError):
        plan(pkm.Design(table=False), path)


def test_plan_cli(tmp_path):
    src = tmp_path / "part.nc"
    src.write_text(GCODE)
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-m", "pkm.cli", "plan", str(src), "--strategy", "all", "--feed", "3000",
                        "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "summary.md", "kappa_vs_time.png", "plan_optimal.csv"} <= names
    assert "animation_optimal.html" in names  # viz is installed in the test environment
    header = (out / "plan_optimal.csv").read_text().splitlines()[0]
    assert header == "t, rho1, rho2, rho3, rho1_dot, rho2_dot, rho3_dot"
    data = np.loadtxt(out / "plan_optimal.csv", delimiter=",", skiprows=1)
    assert data.shape[1] == 7
    summary = json.loads((out / "summary.json").read_text())
    assert "optimal" in summary["plans"]


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--strategy", "fixed"], "fixed: sample"),
        (["--feed", "-5"], "--feed must be > 0"),
        (["--gamma1", "95"], "gamma1"),
    ],
)
def test_plan_cli_errors(tmp_path, args, needle):
    src = tmp_path / "line.json"
    src.write_text('{"polyline": [[0.0, -1.2], [0.0, 1.0]]}')
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-m", "pkm.cli", "plan", str(src), *args, "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() or not any(out.iterdir())


def test_plan_cli_bad_gcode(tmp_path):
    src = tmp_path / "bad.nc"
    src.write_text("G1 X1 F100\nG18\n")
    r = subprocess.run([sys.executable, "-m", "pkm.cli", "plan", str(src), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "line 2: unsupported word 'G18'" in r.stderr


def test_velocity_limits_are_enforced():
    """A fast feed along the table axis with a slow table: refused by every strategy, naming the rate."""
    path = from_description({"polyline": [[0.0, -1.2], [0.0, 1.0]]})
    for s in ("least_norm", "optimal"):
        with pytest.raises(UnreachableError, match="velocity limit|no table motion"):
            plan(D, path, s, feed=0.5, dt=0.05, vmax=[0.05, 0.05, 0.05])
