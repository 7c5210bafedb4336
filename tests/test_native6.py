"""The compiled forward lane on '6d' closures (pkm.core.native's make_plan6 plans).

The C module's '6d' residual and Jacobian are checked against Pinocchio's own (the
FrameAnchorConstraintModel's calc and jacobian) at random configurations, at relative
rotations near 0 and near pi (log3's three branches), and against central differences
of the C residual (at closure the constraint Jacobian is its derivative; away from it
Jlog6 times it is); warm forward kinematics through the lane against the Python path (the
lane switched off) on the community bipeds (../shared/robots, skipped when absent), the
coaxial five-bar (a '6d' weld of a planar loop, a wide passive block) and a spatial robot
of one '6d' and one '3d' closure built here. Lengths in m, angles in rad.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pkm
import pkm.core.forward as fwd
import pkm.core.home as home_mod
import pkm.core.native as native
from pkm.errors import JointLimitError, PkmWarning, UnreachableError
from tests.closed_fixtures import _joint, _link, _robot, load, skew_joints, write

if not native.AVAILABLE:
    if os.environ.get("PKM_REQUIRE_NATIVE") == "1":
        raise RuntimeError("pkm.core._native was not built (PKM_REQUIRE_NATIVE=1): is a C compiler installed?")
    pytest.skip("pkm.core._native not built (no C compiler at install): the Python path only", allow_module_level=True)

ROBOTS = Path(__file__).resolve().parents[1].parent / "shared" / "robots"
COMMUNITY = ("cassie_like", "digit_like_2legs_6D")


def _fixed_to(model: pin.Model, data: pin.Data, parent: str, target: pin.SE3) -> tuple[tuple, tuple]:
    """(xyz, rpy) of a fixed joint on link ``parent`` whose child sits at ``target`` at q = 0."""
    M = data.oMf[model.getFrameId(parent, pin.FrameType.BODY)].inverse() * target
    return tuple(M.translation.tolist()), tuple(pin.rpy.matrixToRpy(M.rotation).tolist())


def mixed_robot(folder: Path):
    """A spatial robot of two loops, both closed at q = 0: a '6d' weld of two branches
    (wA on motor m2, a revolute about x and a prismatic joint along an unaligned axis; wB
    on four revolutes about y, an unaligned axis, z and x: six passive joints, six rows)
    and a '3d' closure (tool on motor ja, an unaligned revolute, a prismatic joint and a
    revolute about x; tip on motor jd and a revolute about y). nv 12, 3 motors, 9 rows,
    9 passive joints."""
    parts = [_link(n) for n in ("base_link", "a", "b", "c", "tool", "d", "e", "g0", "g1", "g2", "wA")]
    parts += [_link(n) for n in ("h1", "h2", "h3", "h4")]
    parts += [
        *skew_joints(),
        _joint("m2", "revolute", "base_link", "g0", (0.0, 0.8, 0.0)),
        _joint("g1", "revolute", "g0", "g1", (0.3, 0.0, 0.1), axis=(1, 0, 0)),
        _joint("g2", "prismatic", "g1", "g2", (0.2, 0.1, 0.0), axis=(0, 0.6, 0.8), limits=(-1, 1)),
        _joint("jwA", "fixed", "g2", "wA", (0.1, 0.0, 0.05), (0.2, 0.1, 0.3)),
        _joint("h1", "revolute", "base_link", "h1", (0.6, 0.9, 0.1), axis=(0, 1, 0)),
        _joint("h2", "revolute", "h1", "h2", (0.0, 0.2, 0.1), (0.1, -0.3, 0.2), axis=(0.6, 0, 0.8)),
        _joint("h3", "revolute", "h2", "h3", (0.1, 0.0, 0.2), axis=(0, 0, 1)),
        _joint("h4", "revolute", "h3", "h4", (0.0, 0.1, 0.1), (0.0, 0.3, 0.0), axis=(1, 0, 0)),
    ]
    model = pin.buildModelFromXML(_robot("mixed", parts))
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    wa = data.oMf[model.getFrameId("wA", pin.FrameType.BODY)]
    tool = data.oMf[model.getFrameId("tool", pin.FrameType.BODY)]
    xyz, rpy = _fixed_to(model, data, "h4", wa)
    parts += [_link("wB"), _joint("jwB", "fixed", "h4", "wB", xyz, rpy)]
    xyz, _ = _fixed_to(model, data, "e", pin.SE3(np.eye(3), tool.translation))
    parts += [_link("tip"), _joint("jtip", "fixed", "e", "tip", xyz, (0.1, 0.2, 0.3))]
    side = {"closed_loop": [["wA", "wB"], ["tool", "tip"]], "type": ["6d", "3d"], "name_mot": ["ja", "jd", "m2"]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return pkm.load(write(folder, "mixed", _robot("mixed", parts), side))


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    out = {
        "coaxial": load(tmp_path_factory.mktemp("coax"), "coaxial_fivebar"),
        "mixed": mixed_robot(tmp_path_factory.mktemp("mixed")),
    }
    if ROBOTS.is_dir():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PkmWarning)
            for name in COMMUNITY:
                out[name] = pkm.load(ROBOTS / name / "robot.urdf")
    return out


def _robot_or_skip(robots, which):
    if which not in robots:
        pytest.skip(f"{which}: ../shared/robots is absent (the community robots' cases are skipped)")
    return robots[which]


def _pinocchio(robot, q):
    """Pinocchio's stacked residual and constraint Jacobian (calc, jacobian) and, per '6d'
    closure, (row slice, c1Mc2)."""
    b = robot._new_buffers()
    r, J = robot.constraints.new_arrays()
    robot.constraints.residual_jacobian(robot.model, b.data, b.constraint_datas, q, r, J, exact=False)
    six = [
        (sl, cd.c1Mc2.copy())
        for sl, cd, k in zip(robot.constraints.slices, b.constraint_datas, robot.constraints.kinds, strict=True)
        if k == "6d"
    ]
    return r, J, six


def _lane_eval(robot, lane, q):
    """The C plan's stacked residual and Jacobian at q (rows put back in stacked order)."""
    n = robot.constraints.size
    F, G = np.empty(n), np.empty((n, robot.model.nv))
    native._native.evaluate(lane.plan, np.ascontiguousarray(q, dtype=float), np.zeros(0), F, G)
    rows = robot.constraint_rows
    order = np.concatenate([rows, np.setdiff1d(np.arange(n), rows)])
    r, J = np.empty(n), np.empty_like(G)
    r[order], J[order] = F, G
    return r, J


def _closed(robot, k, rng):
    """A closed configuration near home (actuated values 0.05 rad away, drawn with rng)."""
    for _ in range(20):
        v = np.zeros(robot.model.nv)
        v[robot.actuated_idx_v] = rng.uniform(-0.05, 0.05, robot.actuated_idx_v.size)
        try:
            return robot.forward(robot.actuated_values(robot.home + v), seed=robot.home)
        except (UnreachableError, JointLimitError):
            continue
    raise AssertionError(f"no closed configuration near home ({k})")


@pytest.mark.parametrize("which", ["coaxial", "mixed", *COMMUNITY])
def test_6d_kinematics_are_pinocchios(robots, which):
    """The C residual and Jacobian equal Pinocchio's to 1e-12 at random configurations
    (1.5 rad), and the C Jacobian is the derivative of the C residual (central
    differences): at closed configurations as it is, elsewhere times Jlog6(c2Mc1) on the
    '6d' rows (pkm.core.forward's exact Jacobian)."""
    robot = _robot_or_skip(robots, which)
    lane = native.forward_lane(robot)
    assert lane is not None
    rng = np.random.default_rng(5)
    home = robot.home
    qs = [home + rng.uniform(-1.5, 1.5, home.size) for _ in range(4)] + [_closed(robot, which, rng)]
    for k, q in enumerate(qs):
        r, J = _lane_eval(robot, lane, q)
        rp, Jp, six = _pinocchio(robot, q)
        np.testing.assert_allclose(r, rp, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J, Jp, rtol=0, atol=1e-12)
        exact = J.copy()
        for sl, M in six:
            exact[sl] = pin.Jlog6(M.inverse()) @ J[sl]
        F6, G6 = np.empty(robot.constraints.size), np.empty_like(J)
        native._native.evaluate6(lane.plan, q, F6, G6, True)  # the exact rows the lane steps with
        order = np.concatenate([robot.constraint_rows, np.setdiff1d(np.arange(r.size), robot.constraint_rows)])
        np.testing.assert_allclose(G6, exact[order], rtol=0, atol=1e-12)
        if k == len(qs) - 1:
            assert np.abs(r).max() <= 1e-10
            np.testing.assert_allclose(exact, J, rtol=0, atol=1e-9)  # at closure the two coincide
        h = 1e-6
        cols = range(q.size) if q.size <= 20 else rng.choice(q.size, 12, replace=False)
        for i in cols:
            e = np.zeros(q.size)
            e[i] = h
            fd = (_lane_eval(robot, lane, q + e)[0] - _lane_eval(robot, lane, q - e)[0]) / (2 * h)
            np.testing.assert_allclose(exact[:, i], fd, rtol=0, atol=1e-7)


@pytest.mark.parametrize("angle", [1e-9, 1e-4, 2e-3, 1.0, 3.0, np.pi - 1e-3, np.pi - 1e-7])
def test_log6_branches_are_pinocchios(robots, angle):
    """Relative rotations of the mixed robot's weld by ``angle`` about a general axis
    (its joint h4 turned from a closed configuration: c1Mc2 = A Rx(angle) A^-1): the
    Taylor branches near 0 (tr >= 3 - eps^(1/3)), the generic one and the one near pi
    (the axis from the diagonal) give Pinocchio's residual and Jacobian to 1e-12."""
    robot = robots["mixed"]
    lane = native.forward_lane(robot)
    q = _closed(robot, "mixed", np.random.default_rng(8))
    q[robot.model.joints[robot.model.getJointId("h4")].idx_q] += angle
    r, J = _lane_eval(robot, lane, q)
    rp, Jp, six = _pinocchio(robot, q)
    ((sl, M),) = six
    assert abs(float(np.linalg.norm(pin.log3(M.rotation))) - angle) <= 1e-9
    np.testing.assert_allclose(r, rp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(J, Jp, rtol=0, atol=1e-12)


@pytest.mark.parametrize("which", ["coaxial", "mixed", *COMMUNITY])
def test_6d_warm_forward_is_the_python_path(robots, which, monkeypatch):
    """Warm forward kinematics (seeds 0.01 and 0.05 away in every passive coordinate),
    with the lane and without it (pkm.core.forward._NATIVE off): the same q to 1e-12,
    closed to 1e-10; the lane closes (code 0) in most of the 0.01 cases, its q the
    forward's bit for bit, so the comparison is not vacuous; the batch entry point gives
    the same numbers."""
    robot = _robot_or_skip(robots, which)
    lane = native.forward_lane(robot)
    assert lane is not None
    rng = np.random.default_rng(4)
    A, S, Q = [], [], []
    taken = 0
    for k in range(10):
        q = _closed(robot, which, rng)
        w = np.zeros(robot.model.nv)
        w[robot.passive_idx_v] = (0.01, 0.05)[k % 2] * rng.choice([-1.0, 1.0], robot.passive_idx_v.size)
        seed, a = q + w, robot.actuated_values(q)
        got = robot.forward(a, seed=seed)
        with monkeypatch.context() as m:
            m.setattr(fwd, "_NATIVE", False)
            ref = robot.forward(a, seed=seed)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
        assert float(np.abs(robot.constraint_residual(got)).max()) <= 1e-10
        s2 = seed.copy()
        s2[robot.actuated_idx_q] = a
        out = np.empty(robot.model.nv)
        code = lane.run(lane.plan, s2, out, 1e-24, 100, 10)[0]
        if code == 0:
            np.testing.assert_array_equal(out, got)
            taken += k % 2 == 0
        A.append(a)
        S.append(seed)
        Q.append(got)
    assert taken >= 4, taken
    Qm, ok = robot.forward_many(np.array(A), np.array(S))
    assert ok.all()
    np.testing.assert_allclose(Qm, np.array(Q), rtol=0, atol=1e-12)


@pytest.mark.parametrize("which", ["coaxial", "mixed", *COMMUNITY])
def test_6d_seeds_far_from_closure(robots, which, monkeypatch):
    """Seeds whose |r|^2 exceeds pkm.core.forward._EXACT_ABOVE (Python's steps take the
    exact derivative of log6 there, and so does the lane) close in the lane (code 0) to
    the Python path's q (1e-12; the coaxial five-bar and cassie have idle motions: a step
    on another Jacobian ends elsewhere along them); seeds 2.5 rad away (a first step
    Python damps) are handed back (code 5), with the same q or error from forward."""
    robot = _robot_or_skip(robots, which)
    lane = native.forward_lane(robot)
    assert lane is not None
    rng = np.random.default_rng(2)
    near = 0.2 if which == "coaxial" else 0.1  # further, most first steps exceed _MAX_STEP (damped)
    taken = 0
    for k in range(8):
        q = _closed(robot, which, rng)
        a = robot.actuated_values(q)
        seed = q.copy()
        seed[robot.passive_idx_v] += (near, 2.5)[k % 2] * rng.choice([-1.0, 1.0], robot.passive_idx_v.size)
        r = robot.constraint_residual(seed)
        code = lane.run(lane.plan, seed, np.empty(robot.model.nv), 1e-24, 100, 10)[0]
        if k % 2:
            assert code == 5
        else:
            taken += code == 0 and float(r @ r) > fwd._EXACT_ABOVE
        outcomes = []
        for flag in (True, False):
            monkeypatch.setattr(fwd, "_NATIVE", flag)
            try:
                outcomes.append(robot.forward(a, seed=seed))
            except UnreachableError as e:
                outcomes.append(str(e))
        monkeypatch.setattr(fwd, "_NATIVE", True)
        if isinstance(outcomes[0], str):
            assert outcomes[0] == outcomes[1]
        else:
            np.testing.assert_allclose(outcomes[0], outcomes[1], rtol=0, atol=1e-12)
    assert taken >= 1, taken


def test_6d_follow_hands_back(robots, monkeypatch):
    """Home's continuation (seedless forward) is handed back by the C follow for '6d'
    plans (code 5: home's Newton steps take the exact Jacobian and a pseudo-inverse), and
    forward gives the Python path's q."""
    robot = robots["mixed"]
    lane = native.forward_lane(robot)
    assert lane is not None
    home = robot.home
    a2 = robot.actuated_values(home) + 0.02
    trial = home.copy()
    trial[robot.actuated_idx_q] = a2
    out = np.empty(robot.model.nv)
    assert lane.follow(lane.plan, home, trial, out, home_mod._TOL, home_mod._NEWTON_ITER, home_mod._CONTRACTION)[0] == 5
    got = robot.forward(a2)
    with monkeypatch.context() as m:
        m.setattr(fwd, "_NATIVE", False)
        m.setattr(home_mod, "_NATIVE", False)
        ref = robot.forward(a2)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def _fresh(robot):
    robot.__dict__.pop("_native_forward", None)
    return native.forward_lane(robot)


def test_a_6d_plan_disagreeing_with_pinocchio_is_refused(robots, monkeypatch):
    """The plan check covers the '6d' rows: c2's rotation of the weld off by 1e-9, or
    its translation, or a joint placement, and the mixed robot gets no lane; with the
    true numbers, it does."""
    robot = robots["mixed"]
    real6 = native._native.make_plan6
    real_rows = native._joint_rows

    def rotated(ints, dbl, kinds, extra):
        extra = extra.copy()
        extra[1] += 1e-9  # slot 0 (the weld): c2's rotation, row 0, column 1
        return real6(ints, dbl, kinds, extra)

    def shifted(ints, dbl, kinds, extra):
        dbl = dbl.copy()
        nj = int(ints[1])
        dbl[15 * (nj - 1) + 12] += 1e-9  # slot 0: c1's translation, x
        return real6(ints, dbl, kinds, extra)

    def moved(m):
        ints, dbl = real_rows(m)
        dbl[9] += 1e-9  # the first joint's placement, x
        return ints, dbl

    try:
        for name, fake in (("make_plan6", rotated), ("make_plan6", shifted)):
            with monkeypatch.context() as m:
                m.setattr(native._native, name, fake)
                assert _fresh(robot) is None, fake.__name__
        with monkeypatch.context() as m:
            m.setattr(native, "_joint_rows", moved)
            assert _fresh(robot) is None
        assert _fresh(robot) is not None
    finally:
        robot.__dict__.pop("_native_forward", None)


def test_malformed_6d_plans_are_refused(robots):
    """make_plan6 refuses kinds of the wrong length or type, a '6d' closure without its
    second slot, unknown kinds, non-finite or non-positive extras, and task rows."""
    robot = robots["mixed"]
    rec = []
    real6 = native._native.make_plan6

    def keep(*args):
        rec.append(tuple(a.copy() for a in args))
        return real6(*args)

    with pytest.MonkeyPatch.context() as m:
        m.setattr(native._native, "make_plan6", keep)
        assert _fresh(robot) is not None
    ints, dbl, kinds, extra = rec[-1]
    assert kinds.tolist() == [1, 2, 0]
    real6(ints, dbl, kinds, extra)
    for bad_kinds in (kinds[:2], kinds.astype(np.int32), np.array([1, 0, 0]), np.array([2, 1, 0]), np.array([0, 0, 3])):
        with pytest.raises(ValueError, match="plan6"):
            real6(ints, dbl, np.asarray(bad_kinds), extra)
    for k, v in ((0, np.nan), (-3, 0.0), (-2, 0.0), (-1, -1.0), (-3, np.inf)):
        bad = extra.copy()
        bad[k] = v
        with pytest.raises(ValueError, match="plan6"):
            real6(ints, dbl, kinds, bad)
    with pytest.raises(ValueError, match="float64"):
        real6(ints, dbl, kinds, extra[:-1])
    with pytest.raises(TypeError):
        real6(ints, dbl, kinds)  # type: ignore[call-arg]


def test_what_the_forward_lane_still_refuses(tmp_path):
    """No forward lane for a '3d' robot with a wide passive block (the rssr: three rows,
    four passive joints) or a floating base."""
    assert native.forward_lane(load(tmp_path, "rssr")) is None
    assert native.forward_lane(load(tmp_path, "floating_leg_mjcf")) is None


_CHILD = r"""
import json, sys, threading, warnings
import numpy as np
import pkm
from pkm.core import native
from pkm.errors import PkmWarning

warnings.simplefilter("ignore", PkmWarning)
robot = pkm.load(sys.argv[1])
q = robot.home
seed = q.copy()
seed[robot.passive_idx_v] += 0.01
lane = native.forward_lane(robot)
threading.stack_size(32768)  # the smallest stack Python allows: the lane's buffers are not on it
res = {}
def work():
    s2 = seed.copy()
    res["code"] = lane.run(lane.plan, s2, np.empty(robot.model.nv), 1e-24, 100, 10)[0]
    res["q"] = robot.forward(robot.actuated_values(q), seed=seed).tolist()
t = threading.Thread(target=work)
t.start()
t.join()
print(json.dumps(res))
"""


def test_6d_lane_in_a_thread_of_32_kb_of_stack(tmp_path, monkeypatch):
    """In a child process (a crash is observed, not fatal), a thread of 32 kB of stack
    runs the '6d' lane (code 0) and gets the Python path's q."""
    import json
    import subprocess
    import sys

    robot = mixed_robot(tmp_path)
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root))
    run = subprocess.run(
        [sys.executable, "-c", _CHILD, str(tmp_path / "mixed.urdf")],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        cwd=root,
    )
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["code"] == 0
    seed = robot.home.copy()
    seed[robot.passive_idx_v] += 0.01
    monkeypatch.setattr(fwd, "_NATIVE", False)
    ref = robot.forward(robot.actuated_values(robot.home), seed=seed)
    np.testing.assert_allclose(out["q"], ref, rtol=0, atol=1e-12)
