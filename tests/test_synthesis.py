"""pkm.synthesis: the paper's isotropic designs and Salisbury & Craig's 2R arm found by the generic path,
a Pareto front, Dask with 1 and 2 workers giving the same designs, failures counted, resume, outputs, CLI."""

from __future__ import annotations

import csv
import json
import math
import os
import time

import numpy as np
import pytest
from scipy.optimize import brentq

from pkm.core.task import Task
from pkm.errors import PkmError
from pkm.synthesis.evaluate import Problem, evaluate_design
from pkm.synthesis.optimize import pareto_mask
from pkm.synthesis.parametric import CallableRobot, PaperMachine, Parameter, XacroRobot
from pkm.synthesis.region import parse_region
from pkm.synthesis.run import JOURNAL, synthesize

from .procs import children

ARM = """<?xml version="1.0"?>
<robot name="arm2r" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="l1" default="1.0"/>
  <xacro:arg name="l2" default="0.5"/>
  <xacro:arg name="q2_lo" default="-3.14159"/>
  <xacro:arg name="q2_hi" default="3.14159"/>
  <link name="base"/><link name="a"/><link name="b"/><link name="tip"/>
  <joint name="q1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>
  <joint name="q2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="$(arg l1) 0 0"/>
    <axis xyz="0 0 1"/><limit lower="$(arg q2_lo)" upper="$(arg q2_hi)" effort="1" velocity="1"/></joint>
  <joint name="fix" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="$(arg l2) 0 0"/></joint>
</robot>
"""


@pytest.fixture
def arm(tmp_path):
    p = tmp_path / "arm.urdf.xacro"
    p.write_text(ARM)
    return p


# --- the paper's result from the generic path ---------------------------------------------------


def paper_isotropic(gamma1: float, rho_max: float = 1.5) -> bool:
    """The paper's condition (docs/model.md section 5, eqs. 17-18), solved here: an isotropic configuration
    gamma2 = gamma3 = g with 2 cos^2(gamma1 - g)(cos^2 g - sin^2 g) = sin^2(2g), whose sliders
    rho1 = rho2 = L sin(g) / sin(gamma1) (section 6) lie within the paper's limits [0, rho_max] m."""
    f = lambda g: 2 * math.cos(gamma1 - g) ** 2 * math.cos(2 * g) - math.sin(2 * g) ** 2  # noqa: E731
    g_max = math.acos(math.sqrt(2) - 1) / 2
    xs = np.linspace(1e-6, g_max, 4001)
    v = [f(x) for x in xs]
    roots = [brentq(f, a, b) for a, b, fa, fb in zip(xs[:-1], xs[1:], v[:-1], v[1:], strict=True) if fa * fb < 0]
    return any(0 <= math.sin(g) / math.sin(gamma1) <= rho_max for g in roots)


def test_paper_machine_synthesis_finds_an_isotropic_design():
    r = synthesize("paper", [("gamma1", math.radians(20), math.radians(80))], budget=12, workers=0, grid=8)
    assert r["best"]["objectives"]["isotropy"] <= 1 + 1e-6
    assert paper_isotropic(r["best"]["params"]["gamma1"])
    assert r["settings"]["task"] == {"frame": "tool", "reference": "table", "rows": "xy"}


def test_accepted_set_agrees_with_the_paper_condition_at_10_designs():
    p = Problem(PaperMachine(), (Parameter("gamma1", 0.05, 1.55),), Task("tool", "table"), ("isotropy",), grid=8)
    table = []
    for deg in (10, 14, 18, 20, 23, 30, 45, 60, 72, 84):
        rec = evaluate_design(p, [math.radians(deg)])
        assert rec["status"] == "ok", rec
        table.append((deg, rec["objectives"]["isotropy"] <= 1 + 1e-6, paper_isotropic(math.radians(deg))))
    assert all(a == b for _, a, b in table), table
    assert {a for _, a, _ in table} == {True, False}  # both sides of the condition are sampled


# --- Salisbury & Craig: the isotropic 2R arm has l2 = l1 / sqrt(2) --------------------------------


def test_2r_arm_isotropy_gives_l2_over_sqrt2(arm):
    r = synthesize(arm, [("l2", 0.2, 1.5)], frame="tip", budget=40, workers=0, grid=8)
    assert r["best"]["params"]["l2"] == pytest.approx(1 / math.sqrt(2), abs=1e-4)
    assert r["best"]["objectives"]["isotropy"] == pytest.approx(1.0, abs=1e-3)


def test_2r_isotropy_value_against_the_closed_form(arm):
    """min over q2 of kappa of the 2R Jacobian, computed here from J = [[-l1 s1 - l2 s12, -l2 s12], [...]]."""
    b = XacroRobot.from_file(arm)
    p = Problem(b, (Parameter("l2", 0.2, 1.5),), Task("tip"), ("isotropy", "size"), grid=8)
    for l2 in (0.3, 0.5, 1.2):
        q2 = np.linspace(0.01, math.pi - 0.01, 20001)
        J = np.array(
            [
                [
                    [-l2 * math.sin(t) * 0 - 1 * 0 - l2 * math.sin(t), -l2 * math.sin(t)],
                    [1 + l2 * math.cos(t), l2 * math.cos(t)],
                ]
                for t in q2
            ]
        )  # at q1 = 0 (kappa does not depend on q1)
        s = np.linalg.svd(J, compute_uv=False)
        want = float(np.min(s[:, 0] / s[:, 1]))
        rec = evaluate_design(p, [l2])
        assert rec["objectives"]["isotropy"] == pytest.approx(want, rel=1e-6)
        assert rec["objectives"]["size"] == pytest.approx(1 + l2)


# --- two objectives ----------------------------------------------------------------------------------


def test_two_objectives_give_a_front_no_evaluated_design_dominates(arm, tmp_path):
    out = tmp_path / "front"
    r = synthesize(
        arm,
        [("l2", 0.2, 1.5)],
        frame="tip",
        objectives=["gci", "workspace"],
        fixed={"q2_lo": 0.2, "q2_hi": math.pi - 0.2},  # one elbow: the forward map is one-to-one
        budget=40,
        workers=0,
        grid=12,
        out=out,
    )
    rows = list(csv.DictReader((out / "designs.csv").read_text().splitlines()))
    ok = [row for row in rows if row["status"] == "ok"]
    F = np.array([[-float(row["gci"]), -float(row["workspace"])] for row in ok])  # both maximised
    front = np.array([[-d["objectives"]["gci"], -d["objectives"]["workspace"]] for d in r["pareto"]])
    assert len(front) >= 3 and len(rows) == r["counts"]["evaluations"]
    for f in front:
        assert not np.any(np.all(F <= f, axis=1) & np.any(F < f, axis=1)), f
    assert pareto_mask(F).sum() == len(front)
    # the area of the 2R annulus sector, 2 pi l1 l2 (cos a - cos(pi - a)), within the analysis' reported error
    # (at grid 12 the faces' chords of the circles lose ~4.5 %: the error says so, and stays under 10 %)
    for d in r["pareto"]:
        l2 = d["params"]["l2"]
        area, err = d["objectives"]["workspace"], d["margins"]["workspace_error"]
        exact = 2 * math.pi * l2 * 2 * math.cos(0.2)
        assert abs(area - exact) <= err <= 0.1 * area, (l2, area, err, exact)
    assert (out / "pareto.png").stat().st_size > 10_000 and (out / "best.urdf").is_file()


# --- Dask: 1 and 2 workers, the same designs; no process left -------------------------------------------


def test_one_and_two_dask_workers_give_identical_results(arm):
    before = set(children(os.getpid()))
    runs = [synthesize(arm, [("l2", 0.2, 1.5)], frame="tip", budget=16, workers=n, grid=6, seed=3) for n in (1, 2)]
    a, b = runs
    assert [r["params"] for r in a.records] == [r["params"] for r in b.records]
    assert [r["objectives"] for r in a.records] == [r["objectives"] for r in b.records]
    assert a["best"] == b["best"] and "LocalCluster of 2" in b["engine"]
    deadline = time.time() + 10
    while set(children(os.getpid())) - before and time.time() < deadline:
        time.sleep(0.1)
    assert not set(children(os.getpid())) - before, "worker processes left behind"


def _always_fails(values):
    raise RuntimeError(f"this design never builds ({values['a']:.3f})")


def test_a_design_that_always_fails_is_counted_not_raised(tmp_path):
    out = tmp_path / "fail"
    r = synthesize(CallableRobot(_always_fails, {"a": 0.5}), [("a", 0.0, 1.0)], budget=10, workers=0, out=out)
    c = r["counts"]
    assert c["failed"] == c["evaluations"] >= 10 and c["ok"] == 0 and r["best"] is None
    assert all("never builds" in rec["reason"] for rec in r.records)
    assert "RuntimeError" in (out / "report.md").read_text()


def test_resume_continues_an_interrupted_run(arm, tmp_path):
    b = XacroRobot.from_file(arm)
    calls = {"n": 0}

    def flaky(values):
        calls["n"] += 1
        if calls["n"] == 9:
            raise KeyboardInterrupt
        return b.build(values)

    def params(values):
        return {k: values[k] for k in ("l1", "l2", "q2_lo", "q2_hi")}

    kw = dict(frame="tip", budget=20, workers=0, grid=6)
    full = synthesize(arm, [("l2", 0.2, 1.5)], **kw)
    out = tmp_path / "run"
    robot = CallableRobot(flaky, b.defaults())
    with pytest.raises(KeyboardInterrupt):
        synthesize(robot, [("l2", 0.2, 1.5)], out=out, **kw)
    journal = out / JOURNAL
    assert len(journal.read_text().splitlines()) == 1 + 8 and not (out / "synthesis.json").exists()
    with pytest.raises(PkmError, match="--resume"):
        synthesize(robot, [("l2", 0.2, 1.5)], out=out, **kw)
    calls["n"] = -(10**6)  # no more interruptions
    again = synthesize(robot, [("l2", 0.2, 1.5)], out=out, resume=True, **kw)
    # only the missing designs were evaluated (and the best one built twice more: its files and figures)
    assert calls["n"] == -(10**6) + len(full.records) - 8 + 2
    assert [r["params"] for r in again.records] == [r["params"] for r in full.records]
    assert again["best"]["params"] == full["best"]["params"] and not journal.exists()
    assert json.loads((out / "synthesis.json").read_text())["counts"]["evaluations"] == len(full.records)
    assert params(b.defaults())  # the builder's parameters are the xacro args


# --- parametric robots, regions, bad input ---------------------------------------------------------------


def test_xacro_finds_its_sidecar_beside_it(tmp_path):
    for name, side in (("five.urdf.xacro", "five.closures.yaml"), ("robot.urdf.xacro", "robot.yaml")):
        d = tmp_path / name.split(".")[0]
        d.mkdir()
        (d / name).write_text(ARM)
        (d / side).write_text("closed_loop: []\ntype: []\nname_mot: [q1, q2]\n")
        assert XacroRobot.from_file(d / name).closures == (d / side).resolve()
    (tmp_path / "lone.urdf.xacro").write_text(ARM)
    assert XacroRobot.from_file(tmp_path / "lone.urdf.xacro").closures is None


def _declared_fivebar(values):
    """A five-bar (base distance d, m) whose sidecar declares its task (tool in prox_1, rows y, x)
    and its home (q = 1.9, 1.2 rad; the loader's would be 0, 0)."""
    from pkm.core.loader import load_urdf
    from pkm.describe.fivebar import FiveBar, fivebar_urdf_text

    side = {
        "closed_loop": [["tool", "tip_2"]],
        "type": ["3d"],
        "name_mot": ["q1", "q2"],
        "effector": "tool",
        "reference": "prox_1",
        "rows": "y,x",
        "home": [1.9, 1.2],
    }
    return load_urdf(fivebar_urdf_text(FiveBar(d=values["d"])), closures=side)


@pytest.mark.parametrize("builder", ["callable", "paper"])
def test_the_files_of_a_design_load_back_with_its_task_and_home(tmp_path, builder):
    """The files a run saves for its best design (``builder.files``) load back with the design's
    ``robot.task`` (frame, reference, rows) and home: a user's robot whose sidecar declares them,
    and the paper's machine (rows xy of J_op)."""
    import pkm

    b = CallableRobot(_declared_fivebar, {"d": 0.5}) if builder == "callable" else PaperMachine()
    values = {"d": 0.45} if builder == "callable" else {"gamma1": 0.7}
    robot = b.build(values)
    for name, text in b.files(values, "best").items():
        (tmp_path / name).write_text(text)
    back = pkm.load(tmp_path / "best.urdf")
    assert back.task == robot.task
    assert robot.task == (Task("tool", "prox_1", ("y", "x")) if builder == "callable" else Task("tool", "table"))
    np.testing.assert_allclose(back.home, robot.home, atol=1e-12)
    np.testing.assert_allclose(back.jacobian(back.home), robot.jacobian(robot.home), atol=1e-12)


def test_bad_input_is_a_clear_error(arm, tmp_path):
    with pytest.raises(PkmError, match="unknown parameter"):
        synthesize(arm, [("l3", 0.2, 1.5)], frame="tip", workers=0)
    with pytest.raises(PkmError, match="LO must be below HI"):
        synthesize(arm, [("l2", 1.5, 0.2)], frame="tip", workers=0)
    with pytest.raises(PkmError, match="needs a task region"):
        synthesize(arm, [("l2", 0.2, 1.5)], frame="tip", objectives=["kappa_max"], workers=0)
    with pytest.raises(PkmError, match="unknown objective"):
        synthesize(arm, [("l2", 0.2, 1.5)], frame="tip", objectives=["speed"], workers=0)
    with pytest.raises(PkmError, match="--workers"):
        synthesize(arm, [("l2", 0.2, 1.5)], frame="tip", workers=-1)
    with pytest.raises(PkmError, match="--scheduler"):
        synthesize(arm, [("l2", 0.2, 1.5)], frame="tip", scheduler="nope", out=tmp_path / "s")
    assert not (tmp_path / "s").exists()
    with pytest.raises(PkmError, match="no xacro file"):
        XacroRobot.from_file(tmp_path / "missing.urdf.xacro")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "designs.csv").write_text("mine")
    with pytest.raises(PkmError, match="designs.csv"):
        synthesize(arm, [("l2", 0.2, 1.5)], frame="tip", workers=0, out=tmp_path / "mine")
    assert (tmp_path / "mine" / "designs.csv").read_text() == "mine"


def test_missing_xacro_names_the_extra(arm, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "xacro", None)  # as if not installed: importing it raises ImportError
    with pytest.raises(PkmError, match=r"pkm-kinematics\[synthesis\]"):
        XacroRobot.from_file(arm)


def test_regions():
    d = parse_region(["disk", "0", "0.9", "0.2"], 0.05)
    assert np.all(np.linalg.norm(d.points - [0, 0.9], axis=1) <= 0.2 + 1e-12)
    assert np.isclose(np.linalg.norm(d.points - [0, 0.9], axis=1).max(), 0.2)  # the rim is checked
    b = parse_region(["box", "0", "0", "1", "0.5"], 0.1)
    assert b.points.min(axis=0).tolist() == [0, 0] and b.points.max(axis=0).tolist() == [1, 0.5]
    assert parse_region(["point", "0.1", "0.2"]).points.tolist() == [[0.1, 0.2]]
    for bad in (["disk", "0", "0"], ["box", "1", "0", "0", "1"], ["circle", "1"], ["point", "x", "1"]):
        with pytest.raises(PkmError):
            parse_region(bad)


def test_size_expression(arm):
    b = XacroRobot.from_file(arm)
    p = Problem(b, (Parameter("l2", 0.2, 1.5),), Task("tip"), ("size",), size_expr="l1 + 2 * l2")
    assert evaluate_design(p, [0.5])["objectives"]["size"] == pytest.approx(2.0)
    p = Problem(b, (Parameter("l2", 0.2, 1.5),), Task("tip"), ("size",), size_expr="__import__('os')")
    assert "on the parameters is allowed" in evaluate_design(p, [0.5])["reason"]


def test_cli_synthesize(tmp_path, capsys):
    from pkm.cli.main import main

    out = tmp_path / "cli"
    rc = main(
        [
            "synthesize",
            "paper",
            "--param",
            "gamma1",
            "0.4",
            "1.3",
            "--budget",
            "6",
            "--grid",
            "6",
            "--workers",
            "0",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    text = capsys.readouterr()
    assert rc == 0, text.err
    assert "isotropy = 1" in text.out
    doc = json.loads((out / "synthesis.json").read_text())
    assert doc["best"]["objectives"]["isotropy"] <= 1 + 1e-6
    assert {"best.urdf", "best.closures.yaml", "convergence.png", "report.md"} <= set(doc["files"])
    rc = main(["synthesize", "paper", "--param", "nope", "0", "1", "--workers", "0", "--out", str(tmp_path / "x")])
    assert rc == 2 and "unknown parameter" in capsys.readouterr().err and not (tmp_path / "x").exists()


# --- a five-bar of the tests' own under kappa_max over a disk -----------------------------------------

FIVEBAR = """<?xml version="1.0"?>
<robot name="fivebar_x" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="d" default="0.5"/>
  <xacro:arg name="l1" default="0.6"/>
  <xacro:arg name="l2" default="0.8"/>
  <xacro:property name="d" value="$(arg d)"/>
  <xacro:property name="l1" value="$(arg l1)"/>
  <xacro:property name="l2" value="$(arg l2)"/>
  <link name="base"/>
  <xacro:macro name="leg" params="i x tip">
    <link name="prox_${i}"/><link name="dist_${i}"/><link name="${tip}"/>
    <joint name="q${i}" type="revolute"><parent link="base"/><child link="prox_${i}"/><origin xyz="${x} 0 0"/>
      <axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>
    <joint name="p${i}" type="revolute"><parent link="prox_${i}"/><child link="dist_${i}"/><origin xyz="${l1} 0 0"/>
      <axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>
    <joint name="fix_${i}" type="fixed"><parent link="dist_${i}"/><child link="${tip}"/>
      <origin xyz="${l2} 0 0"/></joint>
  </xacro:macro>
  <xacro:leg i="1" x="${-d/2}" tip="tool"/>
  <xacro:leg i="2" x="${d/2}" tip="tip_2"/>
</robot>
"""
#: home with both elbows out (leg 1 left of the line O1 P, leg 2 right of O2 P), tool above the base
FIVEBAR_SIDECAR = "closed_loop: [[tool, tip_2]]\ntype: [3d]\nname_mot: [q1, q2]\neffector: tool\nhome: [2.0, 1.1]\n"
DISK = (0.0, 0.9, 0.15)


def fivebar_kappa_max(l1: float, l2: float, d: float = 0.5, n: int = 25) -> float:
    """kappa_max over the disk of the five-bar with both elbows out, from its own analytic model (inf where a
    point is out of reach or singular): q1 = phi1 + alpha1, q2 = phi2 - alpha2 (law of cosines), elbows
    E_i = O_i + l1 (cos q_i, sin q_i), and |P - E_i| = l2 differentiated:
    [P - E_i]^T dP = (P - E_i) . dE_i/dq_i dq_i."""
    x, y, r = DISK
    rr, aa = np.meshgrid(np.linspace(0, r, n), np.linspace(0, 2 * np.pi, 4 * n, endpoint=False))
    P = np.stack([x + rr.ravel() * np.cos(aa.ravel()), y + rr.ravel() * np.sin(aa.ravel())], -1)
    rows, cols = [], []
    for base, sgn in ((np.array([-d / 2, 0.0]), 1.0), (np.array([d / 2, 0.0]), -1.0)):
        v = P - base
        dist = np.linalg.norm(v, axis=1)
        c = (l1**2 + dist**2 - l2**2) / (2 * l1 * dist)
        if np.any(np.abs(c) >= 1):
            return math.inf
        q = np.arctan2(v[:, 1], v[:, 0]) + sgn * np.arccos(c)
        E = base + l1 * np.stack([np.cos(q), np.sin(q)], -1)
        dE = l1 * np.stack([-np.sin(q), np.cos(q)], -1)
        rows.append(P - E)
        cols.append(np.einsum("ij,ij->i", P - E, dE))
    A = np.stack(rows, 1)
    B = np.zeros((len(P), 2, 2))
    B[:, 0, 0], B[:, 1, 1] = cols
    s = np.linalg.svd(np.linalg.solve(A, B), compute_uv=False)
    return float(np.max(s[:, 0] / s[:, 1]))


def test_fivebar_kappa_max_over_a_disk_beats_100_random_designs(tmp_path):
    (tmp_path / "fivebar.urdf.xacro").write_text(FIVEBAR)
    (tmp_path / "fivebar.closures.yaml").write_text(FIVEBAR_SIDECAR)
    region = parse_region(["disk", *map(str, DISK)], 0.075)
    box = [("l1", 0.4, 0.8), ("l2", 0.6, 1.2)]
    r = synthesize(tmp_path / "fivebar.urdf.xacro", box, objectives=["kappa_max"], region=region, budget=30, workers=0)
    best = r["best"]
    l1, l2 = best["params"]["l1"], best["params"]["l2"]
    mine = fivebar_kappa_max(l1, l2)
    assert math.isfinite(mine)  # every disk point reached (both legs) and no singularity: analytic check
    assert best["objectives"]["kappa_max"] == pytest.approx(mine, rel=2e-3)  # the generic value, checked
    rng = np.random.default_rng(7)
    others = [fivebar_kappa_max(rng.uniform(0.4, 0.8), rng.uniform(0.6, 1.2)) for _ in range(100)]
    assert sum(math.isfinite(k) for k in others) >= 30  # enough feasible designs to compare with
    assert mine <= min(others) * (1 + 1e-3), (mine, min(others))
    rec = [x for x in r.records if x["params"] == best["params"]][0]
    assert rec["region_reached"] == len(region.points) and rec["mode"] is not None


def test_local_cluster_listens_on_loopback_only():
    from pkm.synthesis.engine import Engine

    from .procs import listening

    before = set(children(os.getpid()))
    with Engine(workers=1) as e:
        pids = [os.getpid(), *(set(children(os.getpid())) - before)]
        socks = [s for p in pids for s in listening(p)]
        assert socks and all(addr == "0100007F" for addr, _ in socks), socks  # 127.0.0.1 in /proc/net/tcp
        assert 8787 not in {port for _, port in socks}  # no dashboard on the default port
        assert e.map(evaluate_design, None, []) == []
    deadline = time.time() + 10
    while set(children(os.getpid())) - before and time.time() < deadline:
        time.sleep(0.1)
    assert not set(children(os.getpid())) - before


def test_region_requirements_make_infeasible_records(tmp_path):
    (tmp_path / "fivebar.urdf.xacro").write_text(FIVEBAR)
    (tmp_path / "fivebar.closures.yaml").write_text(FIVEBAR_SIDECAR)
    b = XacroRobot.from_file(tmp_path / "fivebar.urdf.xacro")
    box = (Parameter("l1", 0.4, 0.8), Parameter("l2", 0.6, 1.2))
    disk = parse_region(["disk", *map(str, DISK)], 0.075)
    ok = evaluate_design(Problem(b, box, Task("tool"), ("kappa_max", "gci"), region=disk), [0.6, 0.8])
    assert ok["status"] == "ok" and ok["region_reached"] == len(disk.points)
    assert ok["objectives"]["kappa_max"] == pytest.approx(fivebar_kappa_max(0.6, 0.8), rel=2e-3)
    assert 0 < ok["objectives"]["gci"] <= 1 / min(1.0, ok["objectives"]["kappa_max"]) + 1e-12
    tight = Problem(b, box, Task("tool"), ("kappa_max",), region=disk, max_kappa=1.2)
    rec = evaluate_design(tight, [0.6, 0.8])
    assert rec["status"] == "infeasible" and "max-kappa" in rec["reason"] and rec["margins"]["max_kappa"] < 0
    far = parse_region(["point", "0", "3"])
    rec = evaluate_design(Problem(b, box, Task("tool"), ("kappa_max",), region=far), [0.6, 0.8])
    assert rec["status"] == "infeasible" and "not reached" in rec["reason"] and rec["violation"] == 1.0


def test_modes_any_takes_the_best_mode_and_saves_it(tmp_path):
    """With l1 = 0.6, l2 = 0.8 the disk is reached with both elbows out (home's mode) and in other working
    modes; ``any`` keeps the best, which is home's: its kappa_max equals the analytic elbows-out value."""
    (tmp_path / "fivebar.urdf.xacro").write_text(FIVEBAR)
    (tmp_path / "fivebar.closures.yaml").write_text(FIVEBAR_SIDECAR)
    b = XacroRobot.from_file(tmp_path / "fivebar.urdf.xacro")
    box = (Parameter("l1", 0.4, 0.8), Parameter("l2", 0.6, 1.2))
    disk = parse_region(["disk", *map(str, DISK)], 0.075)
    from pkm.synthesis.evaluate import _reach, _seeds

    p = Problem(b, box, Task("tool"), ("kappa_max",), region=disk, modes="any")
    robot = b.build({"l1": 0.6, "l2": 0.8})
    modes = {_reach(robot, p, s).get("mode") for s in _seeds(robot, p)} - {None}
    assert len(modes) >= 2  # other modes are found
    rec = evaluate_design(p, [0.6, 0.8])
    assert rec["status"] == "ok" and tuple(rec["mode"]) in modes
    assert rec["objectives"]["kappa_max"] == pytest.approx(fivebar_kappa_max(0.6, 0.8), rel=2e-3)
