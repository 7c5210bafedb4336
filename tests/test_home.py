"""Home, the default task and one assembly mode for forward kinematics (pkm.core.home).

References: the analytic five-bar (pkm.describe.fivebar.FiveBar's circle intersection),
the Delta and 3-RRR of tests/parallel_fixtures.py, the paper's analytic forward
kinematics (pkm.paper.analytic.forward_c), and the continuation from home by small
warm-started steps. Lengths in m, angles in rad."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

import pkm
from pkm.core.sidecar import parse_sidecar
from pkm.core.task import Task
from pkm.describe.fivebar import FiveBar
from pkm.errors import ClosureSpecError, PkmWarning, UnreachableError
from tests.parallel_fixtures import delta_fk, delta_robot, rrr3_ik, rrr3_modes, rrr3_pose, rrr3_robot, rrr3_texts

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "robots"


@pytest.fixture(scope="module")
def rrr3(tmp_path_factory):
    return rrr3_robot(tmp_path_factory.mktemp("rrr3"))


@pytest.fixture(scope="module")
def delta(tmp_path_factory):
    return delta_robot(tmp_path_factory.mktemp("delta"))


def _continuation(robot, a0, a1, n: int, substeps: int = 20) -> list[np.ndarray]:
    """The configurations at n values along a0 -> a1, followed from home by small
    warm-started steps (each forward solve seeded by the previous)."""
    q = robot.home
    out = []
    for k in range(1, n + 1):
        for j in range(1, substeps + 1):
            lam = (k - 1 + j / substeps) / n
            q = robot.forward(a0 + lam * (a1 - a0), seed=q)
        out.append(q)
    return out


def _sweep(robot, a1, n: int = 30) -> list[np.ndarray]:
    a0 = robot.actuated_values(robot.home)
    a1 = np.asarray(a1, float)
    ref = _continuation(robot, a0, a1, n)
    got = []
    for k, q_ref in enumerate(ref, start=1):
        q = robot.forward(a0 + k / n * (a1 - a0))  # no seed: home's assembly mode
        np.testing.assert_allclose(q, q_ref, atol=1e-8)
        got.append(q)
    return got


def test_fivebar_sweep_stays_on_homes_assembly_mode():
    robot, fb = pkm.load("fivebar"), FiveBar()
    a0 = robot.actuated_values(robot.home)
    p0 = robot.frame_position(robot.home, "tool")[:2]
    mode = next(m for m in (1, -1) if np.allclose(fb.forward(*a0, m), p0, atol=1e-9))
    a1 = a0 + np.array([0.6, -0.5])
    for k, q in enumerate(_sweep(robot, a1), start=1):
        a = a0 + k / 30 * (a1 - a0)
        np.testing.assert_allclose(robot.frame_position(q, "tool")[:2], fb.forward(*a, mode), atol=1e-9)


def test_rrr3_sweep_stays_on_homes_assembly_mode(rrr3):
    a0 = rrr3.actuated_values(rrr3.home)
    a1 = a0 + np.array([0.3, -0.3, 0.0])
    pose0 = rrr3_pose(rrr3, rrr3.home)
    modes = rrr3_modes(a0, pose0)
    for q in _sweep(rrr3, a1):
        pose = rrr3_pose(rrr3, q)
        th = rrr3.actuated_values(q)
        assert rrr3_modes(th, pose) == modes
        d = (th - rrr3_ik(pose, modes) + math.pi) % (2 * math.pi) - math.pi  # the analytic IK agrees
        assert np.abs(d).max() <= 1e-9


def test_delta_sweep_and_the_platform_stays_below_the_base(delta):
    for q in _sweep(delta, [-1.0, -1.0, -1.0]):
        a = delta.actuated_values(q)
        np.testing.assert_allclose(delta.frame_position(q), delta_fk(a, below=True), atol=1e-9)
    q = delta.forward([-1.0, -1.0, -1.0])
    p = delta.frame_position(q)
    assert p[2] < 0 and np.allclose(p, delta_fk([-1.0, -1.0, -1.0], below=True), atol=1e-9)
    assert delta_fk([-1.0, -1.0, -1.0], below=False)[2] > 0  # the other assembly mode is above


def test_paper_machine_sweep():
    from pkm.paper.analytic import forward_c

    robot = pkm.load("assisted_pkm")
    a0 = robot.actuated_values(robot.home)
    for k, q in enumerate(_sweep(robot, [1.2, 0.45, 0.6]), start=1):
        a = a0 + k / 30 * (np.array([1.2, 0.45, 0.6]) - a0)
        np.testing.assert_allclose(robot.frame_position(q, "tool")[:2], forward_c(robot.design, a[0], a[1]), atol=1e-9)


def test_seed_still_chooses_the_mode_and_unreachable_values_raise():
    robot, fb = pkm.load("fivebar"), FiveBar()
    q_home = robot.forward([0.3, 1.2])
    other = None
    for m in (1, -1):
        P = fb.forward(0.3, 1.2, m)
        if not np.allclose(P, robot.frame_position(q_home, "tool")[:2], atol=1e-9):
            p1, p2 = fb.passive_angles(0.3, 1.2, P)
            other = robot.forward([0.3, 1.2], seed=np.array([0.3, p1, 1.2, p2]))
            np.testing.assert_allclose(robot.frame_position(other, "tool")[:2], P, atol=1e-9)
    assert other is not None
    with pytest.raises(UnreachableError):
        robot.forward([math.pi, 0.0])  # the arms cannot meet


def test_home_from_the_sidecar_and_its_errors(tmp_path):
    urdf, side = rrr3_texts()
    spec = parse_sidecar(side)
    assert spec.effector == "platform" and spec.reference is None and spec.home == tuple(side["home"])
    for bad, match in (
        ({"home": [0.0, 0.0]}, "3 actuator"),
        ({"home": [0.0, True, 0.0]}, "home\\[1\\]"),
        ({"home": [0.0, float("nan"), 0.0]}, "home\\[1\\]"),
        ({"home": "up"}, "home"),
        ({"effector": 3}, "effector"),
        ({"reference": ""}, "reference"),
    ):
        with pytest.raises(ClosureSpecError, match=match):
            parse_sidecar({**side, **bad})
    for bad, match in (({"effector": "nope"}, "unknown frame"), ({"home": [4.0, 0.0, 0.0]}, "outside its limits")):
        d = tmp_path / str(len(match))
        d.mkdir()
        (d / "r.urdf").write_text(urdf)
        (d / "r.closures.yaml").write_text(yaml.safe_dump({**side, **bad}))
        with pytest.raises(ClosureSpecError, match=match):
            pkm.load(d / "r.urdf")


def test_home_from_an_mjcf_keyframe(tmp_path):
    inertial = '<inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-3"/>'
    xml = f"""<mujoco model="fourbar"><worldbody><body name="base">{inertial}
      <body name="crank"><joint name="j_crank" type="hinge" axis="0 0 1"/>{inertial}
        <body name="coupler" pos="0.2 0 0"><joint name="j_coupler" type="hinge" axis="0 0 1"/>{inertial}</body>
      </body>
      <body name="rocker" pos="0.6 0 0"><joint name="j_rocker" type="hinge" axis="0 0 1"/>{inertial}</body>
    </body></worldbody>
    <equality><connect body1="coupler" body2="rocker" anchor="0.3 0.4 0"/></equality>
    <actuator><motor joint="j_crank"/></actuator>
    <keyframe><key name="home" qpos="0.3 0 0"/></keyframe></mujoco>"""
    p = tmp_path / "fourbar.xml"
    p.write_text(xml)
    robot = pkm.load(p)
    assert robot.actuated_values(robot.home) == pytest.approx([0.3], abs=1e-15)
    assert np.abs(robot.constraint_residual(robot.home)).max() <= 1e-10


def test_home_is_a_closed_copy():
    robot = pkm.load(ROOT / "examples" / "biglide.urdf")
    h = robot.home
    h[:] = 7.0
    assert np.abs(robot.constraint_residual(robot.home)).max() <= 1e-10


def test_default_tasks():
    assert pkm.load("assisted_pkm").task == Task("tool", "table", "xy")
    assert pkm.load("orthoglide_2dof").task == Task("tool", "table", "xy")
    assert pkm.load("fivebar").task == Task("tool", "world", "xy")  # the last frame of the longest branch
    assert pkm.load(ROOT / "examples" / "biglide.urdf").task == Task("tool", "world", "xy")
    serial = pkm.load(
        """<robot name="two"><link name="base"/><link name="l1"/><link name="l2"/>
        <joint name="q1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
        <joint name="q2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
        <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint></robot>"""
    )
    assert serial.task.frame == "l2" and serial.task.reference == "world"


def _robots():
    out = [("assisted_pkm", None), ("orthoglide_2dof", None), ("fivebar", None)]
    out += [(str(p), None) for p in sorted((ROOT / "examples").glob("*.urdf"))]
    return out


@pytest.mark.parametrize("name", [n for n, _ in _robots()])
def test_jacobian_without_arguments_on_every_robot(name):
    robot = pkm.load(name)
    J = robot.jacobian(robot.home)
    assert J.shape == (len(robot.task.axes), len(robot.actuated)) and np.isfinite(J).all()


@pytest.mark.parametrize("name", ["5bar_linkage", "robot_delta", "cassie_like", "digit_like_2legs_6D"])
def test_jacobian_without_arguments_on_the_community_robots(name):
    path = SHARED / name / "robot.urdf"
    if not path.is_file():
        pytest.skip(f"{SHARED} is absent (the community robots live beside the checkout)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        robot = pkm.load(path)
    J = robot.jacobian(robot.home)
    assert J.shape == (len(robot.task.axes), len(robot.actuated)) and np.isfinite(J).all()
    # the default rows: the ones along which the effector moves (a finite-difference check)
    h = 1e-6
    q0 = robot.home
    a0 = robot.actuated_values(q0)
    for k in range(len(robot.actuated)):
        da = np.zeros_like(a0)
        da[k] = h
        qp, qm = robot.forward(a0 + da, seed=q0), robot.forward(a0 - da, seed=q0)
        fd = (robot.task_coordinates(qp) - robot.task_coordinates(qm)) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, atol=1e-6)


_CHILD = r"""
import json, sys
import numpy as np
from pkm.core import loader
r = loader.load(sys.argv[1], closures=sys.argv[2])
before = r.forward([0.8, 0.7, 0.1]).tolist()
import pkm.paper, pkm.paper.robot, pkm.paper.seed, pkm.describe.bundled, pkm.analysis  # noqa
from pkm.core import hooks
r2 = loader.load(sys.argv[1], closures=sys.argv[2])
after = r2.forward([0.8, 0.7, 0.1]).tolist()
print(json.dumps({"before": before, "after": after, "hooks": len(hooks.seed_functions())}))
"""


def test_importing_a_module_never_changes_forward(tmp_path):
    from pkm.describe.assets import asset_path

    side = tmp_path / "plain.yaml"
    plain = {"closed_loop": [["tool", "C_BC"]], "type": ["3d"], "name_mot": ["rho1", "rho2", "rho3"]}
    side.write_text(json.dumps(plain))
    r = subprocess.run(
        [sys.executable, "-c", _CHILD, str(asset_path("assisted_pkm")), str(side)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=str(ROOT),
    )
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["hooks"] == 0 and out["before"] == out["after"]


def test_a_home_that_does_not_close():
    from pkm.describe.assets import asset_path

    side = {"closed_loop": [["tool", "tip_2"]], "type": ["3d"], "name_mot": ["q1", "q2"], "home": [math.pi, 0.0]}
    robot = pkm.load(asset_path("fivebar"), closures=side)  # the arms cannot meet at (pi, 0)
    with pytest.raises(UnreachableError, match="home"):
        _ = robot.home
    q = robot.forward([0.3, 1.2])  # without a home: from the neutral configuration, as before
    assert np.abs(robot.constraint_residual(q)).max() <= 1e-10
    assert robot.task == Task("tool", "world", "xyz")  # no home to tell the rows the tool moves along


@pytest.mark.parametrize("which", ["fivebar", "biglide", "rrr3", "delta"])
def test_fast_continuation_gives_the_general_configurations(which, rrr3, delta, monkeypatch):
    """forward without a seed: the Python-float / LAPACK continuation
    (pkm.core.home._follow2, LU signs) and the general one (``_FAST`` off) reach the
    same q to 1e-12, along sweeps from home."""
    import pkm.core.home as home_mod
    import pkm.core.inverse as inv

    robot = {
        "fivebar": lambda: pkm.load("fivebar"),
        "biglide": lambda: pkm.load(ROOT / "examples" / "biglide.urdf"),
        "rrr3": lambda: rrr3,
        "delta": lambda: delta,
    }[which]()
    assert robot._fast2 == (which in ("fivebar", "biglide"))  # which fast path is compared
    a0 = robot.actuated_values(robot.home)
    rng = np.random.default_rng(4)
    span = {"fivebar": 0.5, "biglide": 0.05, "rrr3": 0.3, "delta": 0.8}[which]
    for _ in range(6):
        a = np.clip(a0 + rng.uniform(-span, span, a0.size), robot.lower, robot.upper)
        try:
            q_fast = robot.forward(a)
        except UnreachableError:
            with monkeypatch.context() as m:
                m.setattr(inv, "_FAST", False)
                m.setattr(home_mod, "_FAST", False)
                with pytest.raises(UnreachableError):
                    robot.forward(a)
            continue
        with monkeypatch.context() as m:
            m.setattr(inv, "_FAST", False)
            m.setattr(home_mod, "_FAST", False)
            q_gen = robot.forward(a)
        np.testing.assert_allclose(q_fast, q_gen, rtol=0, atol=1e-12)


def test_an_effector_world_or_equal_to_the_reference_is_refused(tmp_path):
    urdf, side = rrr3_texts()
    for k, bad in enumerate(({"effector": "world"}, {"effector": "platform", "reference": "platform"})):
        d = tmp_path / str(k)
        d.mkdir()
        (d / "r.urdf").write_text(urdf)
        (d / "r.closures.yaml").write_text(yaml.safe_dump({**side, **bad}))
        with pytest.raises(ClosureSpecError, match="unknown frame 'world'" if k == 0 else "the same frame 'platform'"):
            pkm.load(d / "r.urdf")


def test_a_reference_that_is_the_default_effector_is_refused():
    src = ROOT / "urdf" / "fivebar.urdf"
    side = yaml.safe_load(src.with_name("fivebar.closures.yaml").read_text())
    robot = pkm.load(src, closures={**side, "reference": "tool"})  # the effector by default: 'tool'
    with pytest.raises(ClosureSpecError, match="reference names the effector frame 'tool'"):
        _ = robot.task


# -- the default task: a frame that cannot move, rows no more than the degrees of freedom ------------
def _fivebar_with(tmp_path, extra: str) -> Path:
    """The bundled five-bar's URDF with its sidecar plus ``extra`` (YAML lines)."""
    src = ROOT / "urdf" / "fivebar.urdf"
    (tmp_path / "fivebar.urdf").write_text(src.read_text())
    (tmp_path / "fivebar.closures.yaml").write_text(src.with_name("fivebar.closures.yaml").read_text() + extra)
    return tmp_path / "fivebar.urdf"


def test_moving_joints_are_the_tree_path_between_frame_and_reference(tmp_path):
    """The five-bar's tree (urdf/fivebar.urdf): tool hangs from dist_1 (p1) on prox_1 (q1), tip_2
    from dist_2 (p2) on prox_2 (q2), both arms from base_link; the floating four-bar's base body
    rides on its free flyer, which is an input, not a motion."""
    from pkm.core.home import moving_joints
    from tests import closed_fixtures as cf

    r = pkm.load("fivebar")
    assert moving_joints(r, "tool") == ("q1", "p1")
    assert moving_joints(r, "tool", "base_link") == ("q1", "p1")
    assert moving_joints(r, "base_link", "tool") == ("q1", "p1")  # relative motion goes both ways
    assert moving_joints(r, "tip_2", "tool") == ("q1", "p1", "q2", "p2")
    assert moving_joints(r, "base_link") == () and moving_joints(r, "universe") == ()
    f = cf.load(tmp_path, "floating_fourbar_mjcf")
    assert moving_joints(f, "base") == () and moving_joints(f, "coupler_end", "base") == ("j_crank", "j_coupler")


def test_a_default_effector_that_cannot_move_warns_once_and_its_task_is_refused(tmp_path):
    """``effector: base_link``: the frame is the base itself. One PkmWarning at load naming it;
    inverse kinematics and the analysis of that task raise PkmError; its Jacobian, asked for
    explicitly, is the zero it is (on the ordinary five-bar too)."""
    from pkm.analysis import analyze
    from pkm.errors import PkmError

    with pytest.warns(PkmWarning, match="frame 'base_link' cannot move relative to 'world'") as seen:
        r = pkm.load(_fivebar_with(tmp_path, "effector: base_link\n"))
    assert sum("cannot move" in str(w.message) for w in seen) == 1
    assert r.task.frame == "base_link"
    q = r.home
    p = r.task_coordinates(q)
    for call in (lambda: r.inverse(p), lambda: r.inverse_path([p]), lambda: r.inverse(p, r.task)):
        with pytest.raises(PkmError, match="frame 'base_link' cannot move relative to 'world'"):
            call()
    with pytest.raises(PkmError, match="frame 'base_link' cannot move relative to 'world'"):
        analyze(r, grid=4)
    fb = pkm.load("fivebar")  # a moving default task: no warning (pytest: warnings are errors)
    assert np.array_equal(fb.jacobian(fb.home, frame="base_link", rows="xyz"), np.zeros((3, 2)))
    with pytest.raises(PkmError, match="frame 'base_link' cannot move"):
        fb.inverse([0.0, 0.0], frame="base_link")
    with pytest.raises(PkmError, match="same frame 'tool'"):  # the caller's own check still speaks first
        fb.inverse([0.0, 0.0], frame="tool", reference="tool")


def _crank_rocker() -> tuple[str, dict]:
    """A planar crank-rocker (m, rad): ground pivots (0, 0) and (0.5, 0); crank 0.2 (motor
    ``a``, limits +-1 so home is a = 0), coupler 0.5, rocker 0.4; at a = 0 the coupler meets
    the rocker at (0.5, 0.4). The effector ``pen`` rides on the coupler at (0.25, 0.1)."""
    from tests import closed_fixtures as F

    parts = [F._link(n) for n in ("base", "crank", "coupler", "coupler_tip", "pen", "rocker", "rocker_tip")]
    parts += [
        F._joint("a", "revolute", "base", "crank", limits=(-1.0, 1.0)),
        F._joint("b", "revolute", "crank", "coupler", (0.2, 0, 0)),
        F._joint("coupler_tip_joint", "fixed", "coupler", "coupler_tip", (0.5, 0, 0)),
        F._joint("pen_joint", "fixed", "coupler", "pen", (0.25, 0.1, 0)),
        F._joint("d", "revolute", "base", "rocker", (0.5, 0, 0)),
        F._joint("rocker_tip_joint", "fixed", "rocker", "rocker_tip", (0.4, 0, 0)),
    ]
    side = {"closed_loop": [["coupler_tip", "rocker_tip"]], "type": ["3d"], "name_mot": ["a"], "effector": "pen"}
    return F._robot("crank_rocker", parts), side


def test_a_one_motor_robot_gets_one_row_the_axis_it_moves_most_along(tmp_path):
    """Mobility 1: the default task has one row, the axis along which the pen moves most at
    home, by central differences of forward kinematics (not the Jacobian); inverse
    kinematics then reaches points of the pen's curve along it. A sidecar's ``rows:`` is kept."""
    from tests import closed_fixtures as F

    urdf, side = _crank_rocker()
    r = pkm.load(F.write(tmp_path / "one", "crank_rocker", urdf, side))
    assert r.mobility == 1 and r.mobility_info.idle == 0
    h = 1e-6
    dp = (r.frame_position(r.forward([h]), "pen") - r.frame_position(r.forward([-h]), "pen")) / (2 * h)
    assert abs(dp[2]) < 1e-9 and min(abs(dp[0]), abs(dp[1])) > 0.01  # planar, moving in x and y
    axis = "xy"[int(np.argmax(np.abs(dp[:2])))]
    assert r.task == Task("pen", "world", (axis,))
    i = "xyz".index(axis)
    for a in (0.15, -0.2):
        target = r.frame_position(r.forward([a]), "pen")[i]
        q = r.inverse([target])
        assert np.abs(r.constraint_residual(q)).max() <= 1e-10
        assert r.frame_position(q, "pen")[i] == pytest.approx(target, abs=1e-10)
        assert r.actuated_values(q)[0] == pytest.approx(a, abs=1e-8)
    declared = pkm.load(F.write(tmp_path / "rows", "crank_rocker", urdf, {**side, "rows": "x,y"}))
    assert declared.task == Task("pen", "world", "xy")


def test_the_default_tasks_of_the_reference_robots_keep_their_rows(rrr3, delta):
    """No more rows than the degrees of freedom: the 3-RRR (3, planar: x, y) and the Delta
    (3: x, y, z) keep every row they move along (test_default_tasks: the paper, the five-bar, the biglide)."""
    assert rrr3.task == Task("platform", "world", "xy")
    assert delta.task == Task("platform", "world", "xyz")


def test_a_frame_that_only_turns_gets_the_rows_it_turns_about(tmp_path):
    """``effector: q1``, the joint's own frame: its origin stays on the axis (no translational
    row moves), it turns about z at q1's rate and not at all with q2 (the URDF: q1 about z at the
    base). Its task is rz (it used to be xyz with an all-zero Jacobian); inverse kinematics of an
    angle sets q1 to it."""
    r = pkm.load(_fivebar_with(tmp_path, "effector: q1\n"))
    assert r.task == Task("q1", "world", "rz")
    np.testing.assert_allclose(r.jacobian(r.home), [[1.0, 0.0]], atol=1e-12)
    q = r.inverse([r.actuated_values(r.home)[0] + 0.1])
    assert r.actuated_values(q)[0] == pytest.approx(r.actuated_values(r.home)[0] + 0.1, abs=1e-10)
