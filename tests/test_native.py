"""The compiled lane of inverse kinematics (pkm.core.native, the C module pkm.core._native).

Its kinematics are checked against Pinocchio (the Python fast path's F and G: frame
placements, constraint residuals and Jacobians) and against central differences of its
own residual; its solves against the Python path (the lane switched off) on the robots
it applies to; its hand-backs (a seed not closed, an unreachable target, a joint limit,
a malformed plan or buffer) against the errors and results of the Python path.
Lengths in m, angles in rad.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import pkm
import pkm.core.inverse as inv
import pkm.core.native as native
from pkm.errors import JointLimitError, UnreachableError
from tests.closed_fixtures import _joint, _link, _robot, skew_joints, write
from tests.parallel_fixtures import delta_robot, rrr3_robot

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

if not native.AVAILABLE:  # not built, or built from another version of its source (native.UNAVAILABLE_REASON)
    if os.environ.get("PKM_REQUIRE_NATIVE") == "1":  # .ci/run: the install must have built it from this source
        raise RuntimeError(f"pkm.core._native is not usable (PKM_REQUIRE_NATIVE=1): {native.UNAVAILABLE_REASON}")
    pytest.skip(f"the Python path only: {native.UNAVAILABLE_REASON}", allow_module_level=True)


def skew_robot(folder):
    """A spatial two-branch robot with every joint kind of the lane: revolute about
    unaligned axes, prismatic along an unaligned axis, RX/RY/RZ, rotated placements, a
    '3d' closure between two fixed frames off their joints."""
    parts = [_link(n) for n in ("base_link", "a", "b", "c", "tool", "d", "e", "tip")]
    parts += [
        *skew_joints(),
        _joint("jtip", "fixed", "e", "tip", (0.35, 0.05, 0.1), (0.1, 0.2, 0.3)),
    ]
    side = {"closed_loop": [["tool", "tip"]], "type": ["3d"], "name_mot": ["ja", "jd"]}
    import warnings

    from pkm.errors import PkmWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)  # it need not close at its home values
        return pkm.load(write(folder, "skew", _robot("skew", parts), side))


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    import warnings

    from pkm.errors import PkmWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return {
            "fivebar": pkm.load("fivebar"),
            "biglide": pkm.load(EXAMPLES / "biglide.urdf"),
            "delta": delta_robot(tmp_path_factory.mktemp("delta")),
            "rrr3": rrr3_robot(tmp_path_factory.mktemp("rrr3")),
            "skew": skew_robot(tmp_path_factory.mktemp("skew")),
        }


def _prob(robot, rows=None, frame=None):
    prob = inv._problem(robot, inv.resolve_task(robot, frame, None, rows))
    return prob, prob.fast_ops(robot.buffers())


@pytest.mark.parametrize(
    ("which", "rows", "frame"),
    [
        ("fivebar", None, None),
        ("biglide", None, "tool"),
        ("delta", None, None),
        ("rrr3", "xy", None),
        ("skew", "xy", "tool"),
        ("skew", "xyz", "tool"),
        ("skew", "z", "c"),
    ],
)
def test_lane_kinematics_are_pinocchios(robots, which, rows, frame):
    """F and G of the C plan equal the Python fast path's (Pinocchio's placements,
    constraint residual and Jacobian, frame Jacobian) at random configurations, and G
    equals central differences of the C plan's own F."""
    robot = robots[which]
    prob, fast = _prob(robot, rows, frame)
    assert fast is not None
    lane = native.build_lane(prob, fast, square=False)
    assert lane is not None
    rng = np.random.default_rng(3)
    target = rng.uniform(-0.5, 0.5, prob.n)
    prob.set_target(target)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, robot.model.nq)
        F, G = lane.evaluate(q, target)
        Fp, Gp = fast.evaluate(q)
        Gp = fast.matrix(Gp)
        np.testing.assert_allclose(F, np.asarray(Fp, dtype=float), rtol=0, atol=1e-13)
        np.testing.assert_allclose(G, Gp, rtol=0, atol=1e-13)
        h = 1e-6
        for i in range(q.size):
            e = np.zeros(q.size)
            e[i] = h
            fd = (lane.evaluate(q + e, target)[0] - lane.evaluate(q - e, target)[0]) / (2 * h)
            np.testing.assert_allclose(G[:, i], fd, rtol=0, atol=1e-8)


def test_the_lane_applies_to_square_systems_only(robots):
    for which, frame, expected in (
        ("fivebar", None, True),
        ("biglide", "tool", True),
        ("delta", None, True),
        ("rrr3", None, False),
    ):
        prob, fast = _prob(robots[which], "xy" if which == "rrr3" else None, frame)
        assert (native.build_lane(prob, fast) is not None) is expected, which


def _off(monkeypatch, fn):
    with monkeypatch.context() as m:
        m.setattr(inv, "_NATIVE", False)
        return fn()


@pytest.mark.parametrize(("which", "frame"), [("fivebar", None), ("biglide", "tool"), ("delta", None)])
def test_lane_solves_are_the_python_paths(robots, which, frame, monkeypatch):
    """Warm and from-home solves, with the lane and without it (the Python fast path):
    the same q to 1e-12, closed to 1e-10, the target reached to 1e-10 m; the lane itself
    converges (code 0) on every one of these cases, so the comparison is not vacuous."""
    robot = robots[which]
    prob, _ = _prob(robot, None, frame)
    x0 = robot.task_coordinates(robot.home, frame)
    rng = np.random.default_rng(7)
    taken = 0
    for _ in range(20):
        x = x0 + rng.uniform(-0.03, 0.03, x0.size)
        q = robot.inverse(x, frame)
        np.testing.assert_allclose(q, _off(monkeypatch, lambda x=x: robot.inverse(x, frame)), rtol=0, atol=1e-12)
        x2 = x + 1e-3 * rng.choice([-1.0, 1.0], x.size)
        w = robot.inverse(x2, frame, seed=q)
        np.testing.assert_allclose(
            w, _off(monkeypatch, lambda x2=x2, q=q: robot.inverse(x2, frame, seed=q)), rtol=0, atol=1e-12
        )
        assert float(np.abs(robot.constraint_residual(w)).max()) <= 1e-10
        np.testing.assert_allclose(robot.task_coordinates(w, frame), x2, rtol=0, atol=1e-10)
        prob.set_target(x2)
        lane = prob._native
        out = np.empty(robot.model.nv)
        code, evals = lane.solve(lane.plan, q, out, prob.target, 1e-12)
        taken += code == 0 and evals >= 2
        if code == 0:
            np.testing.assert_array_equal(out, w)
    assert taken == 20


def test_hand_backs_keep_the_python_paths_answers(robots, monkeypatch, tmp_path):
    """A seed that is not closed, an unreachable target, a target beyond an actuated
    joint's limits: the lane hands back (code > 0), and inverse gives the Python path's
    answer or error."""
    fb = robots["fivebar"]
    prob, _ = _prob(fb)
    fb.inverse(fb.task_coordinates(fb.home) + [0.01, 0.02])  # builds the lane (not another test's call)
    lane = prob._native
    assert lane is not None
    x = fb.task_coordinates(fb.home) + [0.03, -0.02]
    rough = fb.home + 0.05
    prob.set_target(x)
    out = np.empty(4)
    assert lane.solve(lane.plan, rough, out, prob.target, 1e-12)[0] == 1  # not closed
    np.testing.assert_allclose(
        fb.inverse(x, seed=rough), _off(monkeypatch, lambda: fb.inverse(x, seed=rough)), rtol=0, atol=1e-12
    )
    prob.set_target(np.array([3.0, 3.0]))
    assert lane.solve(lane.plan, fb.home, out, prob.target, 1e-12)[0] > 0
    for flag in (True, False):
        monkeypatch.setattr(inv, "_NATIVE", flag)
        with pytest.raises(UnreachableError, match="not reached"):
            fb.inverse([3.0, 3.0])
    monkeypatch.setattr(inv, "_NATIVE", True)
    import warnings

    from pkm.errors import PkmWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        delta = delta_robot(tmp_path, limits=(-0.3, 0.3))  # motors within 0.3 rad
    x = delta.task_coordinates(delta.home) + [0.0, 0.0, 0.1]  # needs the motors at -0.457 rad
    dprob, _ = _prob(delta)
    delta.inverse(delta.task_coordinates(delta.home) + [0.0, 0.0, 0.05])  # builds the lane
    dl = dprob._native
    dprob.set_target(x)
    assert dl.solve(dl.plan, delta.home, np.empty(delta.model.nv), dprob.target, 1e-12)[0] == 4  # limits
    errors = []
    for flag in (True, False):
        monkeypatch.setattr(inv, "_NATIVE", flag)
        with pytest.raises(JointLimitError) as e:
            delta.inverse(x)
        errors.append(str(e.value))
    assert errors[0] == errors[1]


def test_malformed_plans_and_buffers_are_refused(robots):
    """make_plan refuses wrong sizes, versions, indices and non-finite numbers with a
    ValueError; solve refuses buffers of the wrong size or type (nothing written)."""
    from pkm.core import _native

    fb = robots["fivebar"]
    prob, _ = _prob(fb)
    fb.inverse(fb.task_coordinates(fb.home) + [0.01, 0.02])  # builds the lane (not another test's call)
    lane = prob._native
    assert lane is not None
    ints = np.array([_native.PLAN_VERSION] + [0] * 11, dtype=np.int64)
    for bad_ints, bad_dbl in (
        (ints, np.zeros(3)),
        (np.array([99] * 12, dtype=np.int64), np.zeros(3)),
        (np.zeros(3, dtype=np.int64), np.zeros(3)),
        (np.zeros(12, dtype=np.int32), np.zeros(3)),
    ):
        with pytest.raises(ValueError, match="plan"):
            _native.make_plan(bad_ints, bad_dbl)
    q = fb.home
    out = np.full(4, 7.0)
    for args in (
        (lane.plan, q[:3], out, prob.target, 1e-12),
        (lane.plan, q, out[:3], prob.target, 1e-12),
        (lane.plan, q.astype(np.float32), out, prob.target, 1e-12),
        (lane.plan, q, out, np.zeros(5), 1e-12),
    ):
        with pytest.raises(ValueError, match="float64"):
            lane.solve(*args)
    assert (out == 7.0).all()
    with pytest.raises(TypeError):
        lane.solve(lane.plan, q)
    with pytest.raises((TypeError, ValueError)):
        lane.solve("not a plan", q, out, prob.target, 1e-12)
    assert lane.solve(lane.plan, q, q, prob.target, 1e-12)[0] == 6  # out aliasing q0: refused
    assert lane.solve(lane.plan, q, out, prob.target, -1.0)[0] == 6


def test_scalar_arguments_beyond_c_types_are_refused_by_name(robots):
    """solve / forward / follow given an int too large for a float64 (10**400) or a C long
    (10**30) raise ValueError naming the argument (not OverflowError), a value of the wrong
    type a TypeError naming it; a non-finite tolerance or contraction is handed back
    (BAD_INPUT); nothing is written to out in any case."""
    from pkm.core import _native

    fb = robots["fivebar"]
    prob, _ = _prob(fb)
    fb.inverse(fb.task_coordinates(fb.home) + [0.01, 0.02])
    lane, fl = prob._native, native.forward_lane(fb)
    assert lane is not None and fl is not None
    q = fb.home
    out = np.full(4, 7.0)
    big, huge = 10**400, 10**30
    refused = [  # (call, arguments, exception, the argument named)
        (_native.solve, (lane.plan, q, out, prob.target, big), ValueError, "solve: tol"),
        (_native.solve, (lane.plan, q, out, prob.target, -big), ValueError, "solve: tol"),
        (_native.solve, (lane.plan, q, out, prob.target, "1e-12"), TypeError, "solve: tol"),
        (_native.forward, (fl.plan, q, out, big, 20, 5), ValueError, "forward: tol2"),
        (_native.forward, (fl.plan, q, out, 1e-20, huge, 5), ValueError, "forward: max_iter"),
        (_native.forward, (fl.plan, q, out, 1e-20, -huge, 5), ValueError, "forward: max_iter"),
        (_native.forward, (fl.plan, q, out, 1e-20, 20, huge), ValueError, "forward: window"),
        (_native.forward, (fl.plan, q, out, 1e-20, 20.0, 5), TypeError, "forward: max_iter"),
        (_native.forward, (fl.plan, q, out, None, 20, 5), TypeError, "forward: tol2"),
        (_native.follow, (fl.plan, q, q, out, big, 10, 0.5), ValueError, "follow: tol"),
        (_native.follow, (fl.plan, q, q, out, 1e-10, huge, 0.5), ValueError, "follow: newton_iter"),
        (_native.follow, (fl.plan, q, q, out, 1e-10, 10, big), ValueError, "follow: contraction"),
        (_native.follow, (fl.plan, q, q, out, 1e-10, 2.5, 0.5), TypeError, "follow: newton_iter"),
    ]
    for call, args, exc, name in refused:
        with pytest.raises(exc, match=name):
            call(*args)
    for call, args in (
        (_native.solve, (lane.plan, q, out, prob.target, float("inf"))),
        (_native.solve, (lane.plan, q, out, prob.target, float("nan"))),
        (_native.forward, (fl.plan, q, out, float("inf"), 20, 5)),
        (_native.follow, (fl.plan, q, q, out, float("inf"), 10, 0.5)),
        (_native.follow, (fl.plan, q, q, out, 1e-10, 10, float("inf"))),
    ):
        assert call(*args)[0] == _native.BAD_INPUT
    assert (out == 7.0).all()
    # within a C long: accepted, capped by the C module to 100000 iterations
    x = fb.actuated_values(fb.home) + 0.01
    q1 = fb.home.copy()
    q1[fb.actuated_idx_q] = x
    capped = np.empty(4)
    res = _native.forward(fl.plan, q1, out, 1e-20, 10**15, 10**15)
    assert res == _native.forward(fl.plan, q1, capped, 1e-20, 100000, 100000) and res[0] == _native.OK
    np.testing.assert_array_equal(out, capped)


def test_the_module_carries_the_sha256_of_its_source():
    """The module was built from the C source of this checkout (CI: the editable install of
    .ci/run; setup.py compiles the source's sha256 in): its SOURCE_SHA256 is the sha256 of
    pkm/core/_native.c, computed here."""
    import hashlib

    from pkm.core import _native

    source = Path(native.__file__).with_name("_native.c")
    if not source.is_file():
        pytest.skip(f"no C source beside {native.__file__} (a wheel install without it)")
    assert _native.SOURCE_SHA256 == hashlib.sha256(source.read_bytes()).hexdigest()


def test_non_contiguous_and_foreign_seeds_take_the_python_path(robots):
    fb = robots["fivebar"]
    x = fb.task_coordinates(fb.home) + [0.01, 0.02]
    ref = fb.inverse(x)
    Q = np.stack([fb.home, fb.home], axis=1)  # columns: non-contiguous views
    np.testing.assert_allclose(fb.inverse(x, seed=Q[:, 0]), ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fb.inverse(x, seed=fb.home.tolist()), ref, rtol=0, atol=1e-12)


def test_without_the_module_every_solve_is_pythons(robots, monkeypatch):
    """build_lane gives None when the C module is absent (an install without a
    compiler), and inverse still solves."""
    monkeypatch.setattr(native, "_native", None)
    fb = pkm.load("fivebar")
    prob, fast = _prob(fb)
    assert native.build_lane(prob, fast) is None
    x = fb.task_coordinates(fb.home) + [0.02, 0.01]
    q = fb.inverse(x)
    assert prob._native is None
    np.testing.assert_allclose(fb.task_coordinates(q), x, rtol=0, atol=1e-10)


def test_a_plan_disagreeing_with_pinocchio_is_not_used(robots, monkeypatch):
    """The plan is checked against Pinocchio's numbers before use: a plan of a wrong
    model (a joint placement moved by 1e-9 m) is refused."""
    fb = pkm.load("fivebar")
    prob, fast = _prob(fb)
    real = native._joint_rows

    def moved(m):
        ints, dbl = real(m)
        dbl[9] += 1e-9  # the first joint's placement, x
        return ints, dbl

    monkeypatch.setattr(native, "_joint_rows", moved)
    assert native.build_lane(prob, fast) is None
    monkeypatch.setattr(native, "_joint_rows", real)
    assert native.build_lane(prob, fast) is not None


_CHILD_PROBES = r"""
import json, threading, warnings
import numpy as np
import pkm
import pkm.core.inverse as inv
import pkm.core.native as native_mod
from pkm.core import _native

fb = pkm.load("fivebar")
x = fb.task_coordinates(fb.home) + [0.02, -0.01]
out = {}
prob = inv._problem(fb, inv.resolve_task(fb, None, None, None))
fb.inverse(x)  # builds the lane in this thread
lane = prob._native
prob.set_target(x)
q0 = fb.home
# out overlapping q0 or the target (not the same start): refused, nothing read from what is written
buf = np.concatenate([q0, q0, prob.target])
out["shifted"] = _native.solve(lane.plan, buf[:4], buf[1:5], prob.target, 1e-12)[0]
tgt = np.concatenate([np.zeros(3), prob.target])
out["target"] = _native.solve(lane.plan, q0, tgt[:4], tgt[3:5], 1e-12)[0]
fl = native_mod.forward_lane(fb)
out["forward_shifted"] = _native.forward(fl.plan, buf[:4], buf[1:5], 1e-20, 20, 5)[0]
qF = np.concatenate([q0, np.zeros(4)])  # F (5 rows) starting on q0's last entry
try:
    _native.evaluate(lane.plan, qF[:4], prob.target, qF[3:8], np.empty(20))
    out["evaluate"] = "accepted"
except ValueError as e:
    out["evaluate"] = "ValueError"
FG = np.empty(25)
try:
    _native.evaluate(lane.plan, q0, prob.target, FG[:5], FG[4:24])
    out["evaluate_FG"] = "accepted"
except ValueError:
    out["evaluate_FG"] = "ValueError"
# a thread of the smallest stack Python allows (32 kB): the lane's buffers are not on it
threading.stack_size(32768)
res = {}
def work():
    q = fb.inverse(x)
    p = inv._problem(fb, inv.resolve_task(fb, None, None, None))
    res["lane"] = p._native is not None
    res["q"] = q.tolist()
    res["forward"] = fb.forward(fb.actuated_values(q) + 0.01, seed=q).tolist()  # the forward lane
t = threading.Thread(target=work)
t.start()
t.join()
out["thread"] = res
print(json.dumps(out))
"""


def test_crash_probes_in_a_child_process():
    """In a child process (a crash is observed, not fatal): a solve whose out buffer
    overlaps q0 or the target without starting at the same address is refused (code 6:
    before, memcpy of overlapping ranges, then a target read while written); evaluate
    refuses F/G overlapping each other or the other buffers; a solve in a thread of
    32 kB of stack (threading.stack_size's minimum) runs the lane (before, its ~45 kB
    of stack buffers overflowed it: a segfault) and gives the Python path's q; so does
    the forward lane (its own ~35 kB of stack buffers, moved to the heap too), which
    refuses an out overlapping q0 in the same way."""
    import json
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root))
    run = subprocess.run(
        [sys.executable, "-c", _CHILD_PROBES], capture_output=True, text=True, timeout=120, env=env, cwd=root
    )
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["shifted"] == 6
    assert out["target"] == 6
    assert out["evaluate"] == "ValueError"
    assert out["evaluate_FG"] == "ValueError"
    assert out["forward_shifted"] == 6
    assert out["thread"]["lane"] is True
    fb = pkm.load("fivebar")
    x = fb.task_coordinates(fb.home) + [0.02, -0.01]
    import pkm.core.forward as fwd

    with pytest.MonkeyPatch.context() as m:
        m.setattr(inv, "_NATIVE", False)
        m.setattr(fwd, "_NATIVE", False)
        ref = fb.inverse(x)
        ref_fwd = fb.forward(fb.actuated_values(ref) + 0.01, seed=ref)
    np.testing.assert_allclose(out["thread"]["q"], ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["thread"]["forward"], ref_fwd, rtol=0, atol=1e-12)


def test_plan_integers_beyond_int_range_are_refused(robots):
    """make_plan reads int64 entries: one beyond the C int range (2**32 + k was read as
    k: a different plan silently accepted), a flag other than 0/1, or non-positive
    tolerances are refused with a ValueError."""
    from pkm.core import _native

    fb = robots["fivebar"]
    prob, fast = _prob(fb)
    rec = []
    real = _native.make_plan

    def keep(i, d):
        rec.append((i.copy(), d.copy()))
        return real(i, d)

    with pytest.MonkeyPatch.context() as m:
        m.setattr(native._native, "make_plan", keep)
        assert native.build_lane(prob, fast) is not None
    ints, dbl = rec[-1]
    real(ints, dbl)  # the plan itself is accepted
    for k, v in ((2, 2**32 + int(ints[2])), (6, 2**32 + int(ints[6])), (12, 2**32), (8, 2), (9, -1), (1, -(2**32) + 5)):
        bad = ints.copy()
        bad[k] = v
        with pytest.raises(ValueError, match="plan"):
            real(bad, dbl)
    for k in (-3, -2, -1):  # accept_tol, max_step, contraction
        bad_d = dbl.copy()
        bad_d[k] = 0.0
        with pytest.raises(ValueError, match="plan: tolerances"):
            real(ints, bad_d)


def test_tolerances_below_rounding_take_the_python_path(robots, monkeypatch):
    """At tol 1e-16 (below the rounding of the five-bar's residuals, ~1e-16 m) the lane
    converged where the Python path's iterates, a rounding apart, never reach tol
    (before: the lane returned a q, the Python path raised UnreachableError, on these
    three targets); now tolerances below lane.min_tol (2 eps (1 + size)) go to the
    Python path, and the default tol still takes the lane."""
    fb = robots["fivebar"]
    fb.inverse(fb.task_coordinates(fb.home) + [0.01, 0.0])
    prob, _ = _prob(fb)
    assert 1e-16 < prob._native.min_tol < 1e-14  # the five-bar spans ~1.6 m
    for x in (
        [0.6288548183578384, 0.7422047753583358],
        [0.6066587872415938, 0.7438340013643806],
        [0.5824416042266567, 0.7727832957642208],
    ):
        outcomes = []
        for flag in (True, False):
            monkeypatch.setattr(inv, "_NATIVE", flag)
            try:
                outcomes.append(fb.inverse(x, tol=1e-16).tolist())
            except UnreachableError as e:
                outcomes.append(str(e))
        assert outcomes[0] == outcomes[1]
    monkeypatch.setattr(inv, "_NATIVE", True)
    calls = []
    real = prob._native.solve
    monkeypatch.setattr(prob._native, "solve", lambda *a: calls.append(1) or real(*a))
    fb.inverse(fb.task_coordinates(fb.home) + [0.01, 0.01])
    assert calls  # the default tol (1e-12) takes the lane


# -- forward kinematics ----------------------------------------------------------------
def _fwd_off(monkeypatch, fn):
    import pkm.core.forward as fwd

    with monkeypatch.context() as m:
        m.setattr(fwd, "_NATIVE", False)
        return fn()


@pytest.fixture(scope="module")
def paper_robots():
    return {"orthoglide_2dof": pkm.load("orthoglide_2dof"), "assisted_pkm": pkm.load("assisted_pkm")}


@pytest.mark.parametrize("which", ["fivebar", "biglide", "delta", "rrr3", "orthoglide_2dof", "assisted_pkm"])
def test_forward_lane_is_the_python_path(robots, paper_robots, which, monkeypatch):
    """Warm forward kinematics (seeds 0.01-0.1 away in every passive coordinate) and the
    batch entry point, with the lane and without it: the same q to 1e-12, closed to
    1e-10; the lane itself closes (code 0) in every case, so the comparison is not vacuous."""
    robot = {**robots, **paper_robots}[which]
    lane = native.forward_lane(robot)
    assert lane is not None
    rng = np.random.default_rng(4)
    home = robot.home
    A, S, Q = [], [], []
    for k in range(12):
        v = np.zeros(robot.model.nv)
        v[robot.actuated_idx_v] = rng.uniform(-0.05, 0.05, robot.actuated_idx_v.size)
        try:
            q = robot.forward(robot.actuated_values(home + v), seed=home)
        except (UnreachableError, JointLimitError):
            continue
        spread = (0.01, 0.1)[k % 2]
        w = np.zeros(robot.model.nv)
        w[robot.passive_idx_v] = spread * rng.choice([-1.0, 1.0], robot.passive_idx_v.size)
        seed, a = q + w, robot.actuated_values(q)
        got = robot.forward(a, seed=seed)
        ref = _fwd_off(monkeypatch, lambda a=a, seed=seed: robot.forward(a, seed=seed))
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
        assert float(np.abs(robot.constraint_residual(got)).max()) <= 1e-10
        s2 = seed.copy()
        s2[robot.actuated_idx_q] = a
        out = np.empty(robot.model.nv)
        assert lane.run(lane.plan, s2, out, 1e-24, 100, 10)[0] == 0
        np.testing.assert_array_equal(out, got)
        A.append(a)
        S.append(seed)
        Q.append(got)
    assert len(A) >= 8
    Qm, ok = robot.forward_many(np.array(A), np.array(S))
    assert ok.all()
    np.testing.assert_array_equal(Qm, np.array(Q))  # the batch entry point: the same lane, the same numbers


def test_forward_hand_backs_keep_the_python_paths_answers(robots, monkeypatch):
    """A seed far from the solution (2.5 rad off in each passive joint) and actuated
    values for which the loop cannot close: forward gives the Python path's
    configuration and error."""
    fb = robots["fivebar"]
    lane = native.forward_lane(fb)
    home = fb.home
    a = fb.actuated_values(home) + 0.02
    far = home.copy()
    far[fb.passive_idx_v] += 2.5  # q = v
    s2 = far.copy()
    s2[fb.actuated_idx_q] = a
    code = lane.run(lane.plan, s2, np.empty(4), 1e-24, 100, 10)[0]
    got = fb.forward(a, seed=far)
    ref = _fwd_off(monkeypatch, lambda: fb.forward(a, seed=far))
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    assert code > 0 or np.abs(got - ref).max() == 0.0
    msgs = []
    for flag in (True, False):
        import pkm.core.forward as fwd

        monkeypatch.setattr(fwd, "_NATIVE", flag)
        with pytest.raises(UnreachableError) as e:
            fb.forward([3.1, 0.0], seed=home)  # elbows 1.70 m apart, distal links 2 x 0.8 m: cannot meet
        msgs.append(str(e.value))
    assert msgs[0] == msgs[1]


def test_forward_lane_refuses_what_it_cannot_solve(robots, tmp_path):
    """No forward lane for a '3d' robot whose passive block is not square (the rssr: three
    rows, four passive joints; the skew robot's three rows and three passive joints:
    square). '6d' closures: tests/test_native6.py."""
    from tests.closed_fixtures import load

    assert native.forward_lane(load(tmp_path, "rssr")) is None
    assert native.forward_lane(robots["skew"]) is not None


@pytest.mark.parametrize("which", ["fivebar", "biglide", "delta", "rrr3", "orthoglide_2dof", "assisted_pkm"])
def test_seedless_forward_is_the_python_continuation(robots, paper_robots, which, monkeypatch):
    """Forward kinematics without a seed (home's assembly mode, pkm.core.home.follow):
    with the compiled first attempt and without it (the Python continuation), the same q
    to 1e-12; the first attempt converges in C (code 0) for values 0.02-0.1 from home's."""
    import pkm.core.home as home_mod

    robot = {**robots, **paper_robots}[which]
    lane = native.forward_lane(robot)
    home = robot.home
    rng = np.random.default_rng(9)
    taken = 0
    for k in range(8):
        a = robot.actuated_values(home) + rng.uniform(-0.1, 0.1, robot.actuated_idx_v.size) * (k + 1) / 8
        try:
            q = robot.forward(a)
        except (UnreachableError, JointLimitError):
            continue
        with monkeypatch.context() as m:
            m.setattr(home_mod, "_NATIVE", False)
            m.setattr(__import__("pkm.core.forward", fromlist=["_NATIVE"]), "_NATIVE", False)
            ref = robot.forward(a)
        np.testing.assert_allclose(q, ref, rtol=0, atol=1e-12)
        trial = home.copy()
        trial[robot.actuated_idx_q] = a
        out = np.empty(robot.model.nv)
        code = lane.follow(lane.plan, home, trial, out, home_mod._TOL, home_mod._NEWTON_ITER, home_mod._CONTRACTION)[0]
        taken += code == 0
    assert taken >= 6


def test_the_forward_lane_made_before_home_does_not_recurse():
    """The forward lane is checked at the robot's home; made before home is known, home's own
    forward kinematics (a nested call) takes the Python path instead of making the lane again
    (it recursed until RecursionError), and the lane then made is used."""
    fb = pkm.load("fivebar")
    home = fb.home.copy()
    fb.__dict__.pop("_home", None)
    fb.__dict__.pop("_native_forward", None)
    lane = native.forward_lane(fb)
    assert lane is not None and native.forward_lane(fb) is lane
    np.testing.assert_allclose(fb.home, home, rtol=0, atol=1e-12)
