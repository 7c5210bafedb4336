"""Closed-loop inverse kinematics (pkm.core.inverse) against analytic models the tests
build themselves: the five-bar, the biglide of examples/, a planar 3-RRR and a Delta
(tests/parallel_fixtures.py). Lengths in m, angles in rad."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pkm
from pkm.core.task import Task
from pkm.errors import JointLimitError, PkmError, PkmWarning, UnreachableError
from tests.parallel_fixtures import RRR3, Delta, delta_ik, delta_robot, rrr3_ik, rrr3_modes, rrr3_robot

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FB_D, FB_L1, FB_L2 = 0.5, 0.6, 0.8  # the bundled five-bar (pkm.describe.fivebar.FiveBar)
BG_L, BG_A0, BG_B0 = 0.5, -0.3, 0.3  # the biglide (examples/biglide.py)


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def fivebar_ik(p, modes) -> np.ndarray:
    """Motor angles of the five-bar for tool point p: leg i's elbow on side modes[i]."""
    out = []
    for o, s in zip((np.array([-FB_D / 2, 0.0]), np.array([FB_D / 2, 0.0])), modes, strict=True):
        d = np.asarray(p) - o
        D = float(np.hypot(*d))
        out.append(math.atan2(d[1], d[0]) + s * math.acos((FB_L1**2 + D * D - FB_L2**2) / (2 * FB_L1 * D)))
    return np.array(out)


def fivebar_modes(q_act, p) -> tuple[int, ...]:
    out = []
    for o, t in zip((np.array([-FB_D / 2, 0.0]), np.array([FB_D / 2, 0.0])), q_act, strict=True):
        d, e = np.asarray(p) - o, np.array([math.cos(t), math.sin(t)])
        out.append(1 if d[0] * e[1] - d[1] * e[0] > 0 else -1)
    return tuple(out)


def biglide_ik(x, y) -> np.ndarray:
    h = math.sqrt(BG_L**2 - y * y)
    return np.array([x - h - BG_A0, x + h - BG_B0])


@pytest.fixture(scope="module")
def fivebar():
    return pkm.load("fivebar")


@pytest.fixture(scope="module")
def biglide():
    return pkm.load(EXAMPLES / "biglide.urdf")


@pytest.fixture(scope="module")
def rrr3(tmp_path_factory):
    return rrr3_robot(tmp_path_factory.mktemp("rrr3"))


@pytest.fixture(scope="module")
def delta(tmp_path_factory):
    return delta_robot(tmp_path_factory.mktemp("delta"))


def _closed(robot, q, tol=1e-10):
    assert float(np.abs(robot.constraint_residual(q)).max()) <= tol


def test_fivebar_against_the_analytic_inverse(fivebar):
    home = fivebar.home
    p0 = fivebar.frame_position(home, "tool")[:2]
    modes = fivebar_modes(fivebar.actuated_values(home), p0)
    rng = np.random.default_rng(1)
    for _ in range(12):
        p = p0 + rng.uniform(-0.15, 0.15, 2)
        q = fivebar.inverse(p)
        _closed(fivebar, q)
        np.testing.assert_allclose(_wrap(fivebar.actuated_values(q) - fivebar_ik(p, modes)), 0, atol=1e-9)
        np.testing.assert_allclose(fivebar.frame_position(q, "tool")[:2], p, atol=1e-10)
        # round trip: forward kinematics of the actuated values gives the target back
        q2 = fivebar.forward(fivebar.actuated_values(q))
        np.testing.assert_allclose(fivebar.task_coordinates(q2), p, atol=1e-9)


def test_fivebar_keeps_the_seeds_working_mode(fivebar):
    home = fivebar.home
    p0 = fivebar.frame_position(home, "tool")[:2]
    modes = fivebar_modes(fivebar.actuated_values(home), p0)
    other = (-modes[0], modes[1])
    a = fivebar_ik(p0, other)  # the same tool point with leg 1's elbow on its other side
    seed = fivebar.forward(a, seed=fivebar.inverse(p0))
    assert fivebar_modes(fivebar.actuated_values(seed), fivebar.frame_position(seed, "tool")[:2]) == other
    p = p0 + np.array([0.05, -0.04])
    q = fivebar.inverse(p, seed=seed)
    np.testing.assert_allclose(_wrap(fivebar.actuated_values(q) - fivebar_ik(p, other)), 0, atol=1e-9)


def test_biglide_against_its_analytic_model(biglide):
    for x, y in ((0.0, 0.4), (0.05, 0.42), (-0.08, 0.38), (0.05, 0.45)):
        q = biglide.inverse([x, y], frame="tool", reference="world", rows="xy")
        _closed(biglide, q)
        np.testing.assert_allclose(biglide.actuated_values(q), biglide_ik(x, y), atol=1e-9)
        q2 = biglide.forward(biglide.actuated_values(q))
        np.testing.assert_allclose(biglide.frame_position(q2, "tool")[:2], [x, y], atol=1e-9)


def test_rrr3_planar_pose_x_y_rz(rrr3):
    home = rrr3.home
    theta0 = rrr3.actuated_values(home)
    modes = rrr3_modes(theta0, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(_wrap(theta0 - rrr3_ik((0.0, 0.0, 0.0), modes)), 0, atol=1e-12)  # the sidecar's home
    for pose in ((0.03, -0.02, 0.1), (-0.05, 0.04, -0.2), (0.0, 0.06, 0.3)):
        q = rrr3.inverse(pose, rows="x,y,rz")
        _closed(rrr3, q)
        np.testing.assert_allclose(_wrap(rrr3.actuated_values(q) - rrr3_ik(pose, modes)), 0, atol=1e-9)
        np.testing.assert_allclose(rrr3.task_coordinates(q, rows="x,y,rz"), pose, atol=1e-10)
        q2 = rrr3.forward(rrr3.actuated_values(q))
        np.testing.assert_allclose(rrr3.task_coordinates(q2, rows=("x", "y", "rz")), pose, atol=1e-9)


def test_rrr3_redundant_xy_is_the_minimum_norm_solution(rrr3):
    """Two rows, three motors: a one-parameter family of solutions (the platform angle);
    the result is the one closest to the seed."""
    home = rrr3.home
    target = np.array([0.02, -0.015])
    q = rrr3.inverse(target, rows="xy")
    _closed(rrr3, q)
    np.testing.assert_allclose(rrr3.task_coordinates(q, rows="xy"), target, atol=1e-10)
    phis = np.linspace(-0.05, 0.05, 201)
    dist = [np.linalg.norm(rrr3.inverse([*target, f], rows="x,y,rz") - home) for f in phis]
    phi = rrr3.task_coordinates(q, rows="rz")[0]
    assert abs(phi - phis[int(np.argmin(dist))]) <= 1e-3
    assert np.linalg.norm(q - home) <= min(dist) + 1e-6


def test_rrr3_se3_target_of_six_rows(rrr3):
    M = pin.SE3(pin.exp3(np.array([0.0, 0.0, 0.15])), np.array([0.02, 0.01, 0.0]))
    q = rrr3.inverse(M, rows="full")
    np.testing.assert_allclose(rrr3.task_coordinates(q, rows="x,y,rz"), [0.02, 0.01, 0.15], atol=1e-10)


def test_delta_against_its_analytic_inverse(delta):
    assert delta.task == Task("platform", "world", "xyz")
    rng = np.random.default_rng(3)
    p0 = delta.frame_position(delta.home)
    for _ in range(8):
        p = p0 + rng.uniform(-0.08, 0.08, 3)
        q = delta.inverse(p)
        _closed(delta, q)
        np.testing.assert_allclose(delta.actuated_values(q), delta_ik(p), atol=1e-9)
        q2 = delta.forward(delta.actuated_values(q))
        np.testing.assert_allclose(delta.frame_position(q2), p, atol=1e-9)


def test_paper_machine_default_task(tmp_path):
    """The paper's machine: tool in the table frame (its sidecar's task); three sliders, two rows."""
    r = pkm.load("assisted_pkm")
    target = np.array([0.05, 0.9])
    q = r.inverse(target)
    _closed(r, q)
    np.testing.assert_allclose(r.task_coordinates(q), target, atol=1e-10)
    np.testing.assert_allclose(r.frame_position(q, "tool", "table")[:2], target, atol=1e-10)


def test_path_follows_and_says_where_it_stops(fivebar):
    p0 = fivebar.frame_position(fivebar.home, "tool")[:2]
    t = np.linspace(0, 2 * math.pi, 25)
    circle = p0 + 0.1 * np.stack([np.cos(t), np.sin(t)], -1) - [0.1, 0.0]
    res = fivebar.inverse_path(circle)
    assert res.complete and res.configurations.shape == (25, fivebar.model.nq)
    for q, p in zip(res.configurations, circle, strict=True):
        np.testing.assert_allclose(fivebar.frame_position(q, "tool")[:2], p, atol=1e-10)
    bad = circle.copy()
    bad[10] = [5.0, 5.0]  # far out of reach
    res = fivebar.inverse_path(bad)
    assert res.stopped == 10 and res.configurations.shape == (10, fivebar.model.nq)
    assert isinstance(res.error, UnreachableError) and "target 10" in res.reason


def test_bad_input(fivebar, biglide):
    home = fivebar.home
    for target, match in (
        ([0.1], "2 values"),
        ([0.1, float("nan")], "non-finite"),
        ([0.1, 1j], "complex"),
        ("ab", "numbers"),
    ):
        with pytest.raises(PkmError, match=match):
            fivebar.inverse(target)
    with pytest.raises(PkmError, match="unknown frame"):
        fivebar.inverse([0.0, 1.0], frame="nope")
    with pytest.raises(PkmError, match="unknown task row"):
        fivebar.inverse([0.0, 1.0], rows="x,w")
    with pytest.raises(PkmError, match="not both"):
        fivebar.inverse([0.0, 1.0], frame=Task("tool"), rows="xy")
    with pytest.raises(PkmError, match="six rows"):
        fivebar.inverse(pin.SE3.Identity())
    with pytest.raises(UnreachableError, match="not reached"):
        fivebar.inverse([3.0, 3.0])
    # the biglide's carriages stop at +-0.15 m: x = 0.3 needs rho2 > 0.15
    with pytest.raises((JointLimitError, UnreachableError), match="rho"):
        biglide.inverse([0.3, 0.4])
    np.testing.assert_array_equal(fivebar.home, home)  # nothing changed


def test_task_coordinates_match_pinocchio(rrr3):
    q = rrr3.inverse([0.01, 0.02, -0.1], rows="x,y,rz")
    data = rrr3.model.createData()
    pin.framesForwardKinematics(rrr3.model, data, q)
    M = data.oMf[rrr3.model.getFrameId("platform")]
    phi = math.atan2(M.rotation[1, 0], M.rotation[0, 0])
    np.testing.assert_allclose(rrr3.task_coordinates(q, rows="rz,x"), [phi, M.translation[0]], atol=1e-14)
    assert RRR3() == RRR3() and Delta() == Delta()


def test_floating_base_and_overdetermined_tasks(tmp_path):
    from tests import closed_fixtures as cf

    r = cf.load(tmp_path, "floating_fourbar_mjcf")
    base = r.home.copy()
    base[:7] = [0.1, -0.2, 0.3, 0.0, 0.0, math.sin(0.2), math.cos(0.2)]  # the base moved: the seed's pose is kept
    x = r.task_coordinates(base, "coupler_end", "base", "x")
    q = r.inverse(x + 0.01, "coupler_end", "base", "x", seed=base)
    np.testing.assert_allclose(q[:7], base[:7], atol=0)
    np.testing.assert_allclose(r.task_coordinates(q, "coupler_end", "base", "x"), x + 0.01, atol=1e-10)
    _closed(r, q)
    rssr = cf.load(tmp_path, "rssr")  # one degree of freedom moving frames: two rows (y, z) are overdetermined
    with pytest.raises(UnreachableError, match="1 degree"):
        rssr.inverse(rssr.task_coordinates(rssr.home, rows="y,z") + 0.01, rows="y,z")


def test_a_seed_that_is_not_closed_is_closed_first(fivebar):
    p = fivebar.task_coordinates(fivebar.home) + [0.03, -0.02]
    rough = fivebar.home + 0.05  # every coordinate off by 0.05 rad: not closed
    q = fivebar.inverse(p, seed=rough)
    _closed(fivebar, q)
    np.testing.assert_allclose(q, fivebar.inverse(p), atol=1e-9)
    with pytest.raises(PkmError, match="configuration"):
        fivebar.inverse(p, seed=[0.0, 1.0])


def _general_and_fast(monkeypatch, robot, solve):
    """solve() on the fast path and on the general one (``_FAST`` off: numpy's linalg,
    the generic evaluation), in that order."""
    import pkm.core.home as home_mod
    import pkm.core.inverse as inv

    fast = solve()
    with monkeypatch.context() as m:
        m.setattr(inv, "_FAST", False)
        m.setattr(home_mod, "_FAST", False)
        general = solve()
    return fast, general


@pytest.mark.parametrize("which", ["fivebar", "biglide", "rrr3", "delta"])
def test_fast_path_gives_the_general_paths_configurations(which, request, monkeypatch):
    """The fast path (Python floats / LAPACK, pkm.core.inverse._Fast) and the general one
    reach the same q to 1e-12: warm (a seed 1-10 mm away), from home, along a path."""
    import pkm.core.inverse as inv

    robot = request.getfixturevalue(which)
    rows = "xy" if which in ("fivebar", "biglide", "rrr3") else "xyz"
    kind = {"fivebar": inv._Fast22, "biglide": inv._Fast22, "rrr3": inv._Fast, "delta": inv._Fast}[which]
    prob = inv._problem(robot, inv.resolve_task(robot, "tool" if which == "biglide" else None, None, rows))
    assert type(prob.fast_ops(robot.buffers())) is kind  # the comparison below is not vacuous
    frame = "tool" if which == "biglide" else None
    x0 = robot.task_coordinates(robot.home, frame, None, rows)
    rng = np.random.default_rng(11)
    for _ in range(6):
        x = x0 + rng.uniform(-0.04, 0.04, x0.size)
        q_fast, q_gen = _general_and_fast(monkeypatch, robot, lambda x=x: robot.inverse(x, frame, None, rows))
        np.testing.assert_allclose(q_fast, q_gen, rtol=0, atol=1e-12)
        x2 = x + rng.uniform(-0.01, 0.01, x.size)
        w_fast, w_gen = _general_and_fast(
            monkeypatch, robot, lambda x2=x2, q=q_fast: robot.inverse(x2, frame, None, rows, seed=q)
        )
        np.testing.assert_allclose(w_fast, w_gen, rtol=0, atol=1e-12)
        _closed(robot, w_fast)
        np.testing.assert_allclose(robot.task_coordinates(w_fast, frame, None, rows), x2, atol=1e-10)
    t = np.linspace(0.0, 1.0, 8)[:, None]
    path = x0 + t * rng.uniform(-0.05, 0.05, x0.size)
    p_fast, p_gen = _general_and_fast(monkeypatch, robot, lambda: robot.inverse_path(path, frame, None, rows))
    assert p_fast.complete and p_gen.complete
    np.testing.assert_allclose(p_fast.configurations, p_gen.configurations, rtol=0, atol=1e-12)


def test_fast_path_keeps_the_errors(fivebar, delta, monkeypatch):
    """Unreachable targets raise the same errors on both paths."""
    for robot, x in ((fivebar, [3.0, 3.0]), (delta, [0.0, 0.0, -3.0])):
        for flag in (True, False):
            with monkeypatch.context() as m:
                import pkm.core.inverse as inv

                m.setattr(inv, "_FAST", flag)
                with pytest.raises(UnreachableError, match="not reached"):
                    robot.inverse(x)


def test_a_task_measured_in_its_own_frame_is_refused():
    robot = pkm.load("fivebar")
    for call in (robot.inverse, robot.inverse_path):
        with pytest.raises(PkmError, match="same frame 'tool'"):
            call([[0.0, 0.0]] if call is robot.inverse_path else [0.0, 0.0], frame="tool", reference="tool")


def test_se3_targets_of_a_task_without_six_rows_are_refused_before_solving():
    robot = pkm.load("fivebar")
    with pytest.raises(PkmError, match="six rows"):
        robot.inverse_path([pin.SE3.Identity(), pin.SE3.Identity()])


@pytest.mark.parametrize(
    "M",
    [
        pin.SE3(np.eye(3), np.array([np.nan, 0.0, 0.0])),
        pin.SE3(np.eye(3), np.array([0.0, np.inf, 0.0])),
        pin.SE3(np.full((3, 3), np.nan), np.zeros(3)),
        pin.SE3(2.0 * np.eye(3), np.zeros(3)),
        pin.SE3(np.diag([1.0, 1.0, -1.0]), np.zeros(3)),
    ],
)
def test_a_se3_target_that_is_not_a_placement_is_refused(M):
    robot = pkm.load("fivebar")
    with pytest.raises(PkmError, match="pin.SE3 target") as info:
        robot.inverse(M, rows="full")
    assert not isinstance(info.value, UnreachableError)


def test_inverse_path_refuses_a_bad_placement_before_solving():
    robot = pkm.load("fivebar")
    good = pin.SE3(pin.exp3(np.array([0.0, 0.0, robot.task_coordinates(robot.home, rows="full")[5]])), np.zeros(3))
    with pytest.raises(PkmError, match="target 1: the pin.SE3 target has non-finite"):
        robot.inverse_path([good, pin.SE3(np.eye(3), np.array([np.nan, 0.0, 0.0]))], rows="full")


@pytest.mark.parametrize("which", ["fivebar", "biglide"])
def test_one_call_lane_is_solve_in_its_common_case(which, request):
    """``_Fast22.solve`` (the warm lane of two-motor robots) gives ``_solve``'s q bit for
    bit where it applies, applies to warm solves (the comparison is not vacuous), and
    hands over (None) where the seed is not closed or the target needs a mode change."""
    import pkm.core.inverse as inv

    robot = request.getfixturevalue(which)
    frame = "tool" if which == "biglide" else None
    prob = inv._problem(robot, inv.resolve_task(robot, frame, None, "xy"))
    fast = prob.fast_ops(robot.buffers())
    assert type(fast) is inv._Fast22
    x0 = robot.task_coordinates(robot.home, frame, None, "xy")
    rng = np.random.default_rng(3)
    taken = 0
    for _ in range(8):
        seed = robot.inverse(x0 + rng.uniform(-0.03, 0.03, 2), frame, None, "xy")
        prob.set_target(robot.task_coordinates(seed, frame, None, "xy") + rng.uniform(-0.005, 0.005, 2))
        before = seed.copy()
        q = fast.solve(seed, 1e-12)
        np.testing.assert_array_equal(seed, before)  # the seed is not modified
        ref = inv._solve(prob, seed.copy(), 1e-12)
        if q is not None:
            taken += 1
            np.testing.assert_array_equal(q, ref)
    assert taken >= 6
    open_seed = robot.home.copy()
    open_seed[robot.passive_idx_v[0]] += 0.05  # not closed (q = v here): forward first, in _solve
    assert fast.solve(open_seed, 1e-12) is None


def _answer(solve):
    """('q', q) or (error type, message) of solve()."""
    try:
        return ("q", solve())
    except PkmError as exc:
        return (type(exc).__name__, str(exc))


def test_early_stops_keep_every_answer(tmp_path, rrr3, fivebar, monkeypatch):
    """The certified early stops (pkm.core.inverse._CERTIFY: a Newton iteration that can no
    longer converge by the Lipschitz bound, a held continuation with no task error stopped
    after its first attempt) give every answer of the full iterations: the same q bit for
    bit, or the same error and message, for targets inside, near and beyond the workspace
    and the joint limits (a Delta with motors limited to +-0.3 rad: joints held at their
    limits), from home and from a warm seed, with the compiled lane and without, at the
    core's smallest step and at the cell tests' (1/16). The stops do fire, and save work."""
    import pkm.core.inverse as inv

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        delta = delta_robot(tmp_path, limits=(-0.3, 0.3))
    fired = [0]
    certify = inv._cannot_converge

    def counted(*args):
        out = certify(*args)
        fired[0] += out
        return out

    monkeypatch.setattr(inv, "_cannot_converge", counted)
    evaluations = {True: 0, False: 0}
    evaluate = inv._Fast.evaluate
    rng = np.random.default_rng(17)
    kinds = set()
    for robot, rows, spread in ((delta, "xyz", 0.25), (rrr3, "xy", 0.3), (fivebar, "xy", 0.6)):
        x0 = robot.task_coordinates(robot.home, None, None, rows)
        warm = robot.inverse(x0 + 0.01, None, None, rows)
        for _ in range(8):
            x = x0 + rng.uniform(-spread, spread, x0.size)
            for seed in (None, warm):
                for native in (True, False):
                    for fraction in (inv._MIN_FRACTION, 1.0 / 16):
                        got = {}
                        for flag in (True, False):

                            def ev(self, q, flag=flag):
                                evaluations[flag] += 1
                                return evaluate(self, q)

                            with monkeypatch.context() as m:
                                m.setattr(inv, "_CERTIFY", flag)
                                m.setattr(inv, "_NATIVE", native)
                                m.setattr(inv._Fast, "evaluate", ev)
                                got[flag] = _answer(
                                    lambda r=robot, x=x, w=rows, s=seed, f=fraction: inv.inverse(
                                        r, x, None, None, w, s, _min_fraction=f
                                    )
                                )
                        a, b = got[True], got[False]
                        assert a[0] == b[0], (robot.name, x, a, b)
                        if a[0] == "q":
                            assert np.array_equal(a[1], b[1])
                        else:
                            assert a[1] == b[1]
                        kinds.add(a[0])
    assert {"q", "JointLimitError", "UnreachableError"} <= kinds  # every kind of answer was compared
    assert fired[0] > 0
    assert evaluations[True] < 0.8 * evaluations[False], evaluations


def test_the_certificates_premises_hold_on_real_iterations(tmp_path, monkeypatch):
    """On the full Newton iterations (``_CERTIFY`` off) of cell-test-like solves of a Delta
    with motors limited to +-0.3 rad (held joints, targets beyond the workspace), at every
    iterate k >= 1: every later iterate lies within D = n_{k-1} + (iterations left) 1e3 tol
    of q_k (max norm; n_{k-1} the previous step), and every later |F|_inf is at least
    |F_k|_inf - L D (L: the bound's Lipschitz constant in that box) - what
    :func:`pkm.core.inverse._cannot_converge` relies on; and where it says an iteration
    cannot converge, the iteration did not."""
    import pkm.core.inverse as inv

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        delta = delta_robot(tmp_path, limits=(-0.3, 0.3))
    runs = []
    newton, evaluate, step = inv._Fast.newton, inv._Fast.evaluate, inv._Fast.step
    rec: list = []

    def ev(self, q):
        F, G = evaluate(self, q)
        rec.append(("x", q.copy(), F))  # F is shifted in place by the iteration afterwards
        return F, G

    def st(self, G, F):
        dq = step(self, G, F)
        rec.append(("n", float(np.abs(dq).max())))
        return dq

    def nw(self, q, scale, tol, first=None):
        rec.clear()
        if first is not None:
            rec.append(("x", q.copy(), first[0]))
        out = newton(self, q, scale, tol, first)
        runs.append((self.bound, tol, list(rec), out[1]))
        return out

    monkeypatch.setattr(inv, "_CERTIFY", False)
    monkeypatch.setattr(inv, "_NATIVE", False)
    monkeypatch.setattr(inv._Fast, "evaluate", ev)
    monkeypatch.setattr(inv._Fast, "step", st)
    monkeypatch.setattr(inv._Fast, "newton", nw)
    x0 = delta.task_coordinates(delta.home)
    rng = np.random.default_rng(23)
    for _ in range(10):
        _answer(lambda: delta.inverse(x0 + rng.uniform(-0.25, 0.25, 3)))
    checked = fired = 0
    for bound, tol, rec, ok in runs:
        qs = [r[1] for r in rec if r[0] == "x"]
        rho = [float(np.abs(r[2]).max()) for r in rec if r[0] == "x"]
        steps = [r[1] for r in rec if r[0] == "n"]
        for k in range(1, len(qs)):
            left = inv._NEWTON_ITER - k
            D = steps[k - 1] + left * 1e3 * tol
            L = bound.lipschitz(qs[k], D)
            for m in range(k + 1, len(qs)):
                assert float(np.abs(qs[m] - qs[k]).max()) <= D * (1 + 1e-12)
                assert rho[m] >= rho[k] - L * D - 1e-12
                checked += 1
            if inv._cannot_converge(bound, qs[k], rho[k], steps[k - 1], left, tol):
                fired += 1
                assert not ok
    assert checked > 500 and fired > 20, (checked, fired)
