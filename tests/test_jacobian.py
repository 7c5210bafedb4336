"""Generic J_op (Pinocchio constraint Jacobians) against the closed form and finite differences."""

import math

import numpy as np
import pytest

import pkm
from pkm import PkmError, SingularityError, UnreachableError
from pkm.paper.analytic import forward_c, gammas
from pkm.paper.closed_form import J_op

from .conftest import sample_working_configurations

rng = np.random.default_rng(3)


def _random_pairs(n):
    pairs = []
    for _ in range(n // 5):
        d = pkm.Design(rng.uniform(math.radians(15), math.radians(75)), rng.uniform(-math.pi, math.pi))
        for rho in sample_working_configurations(d, 5, rng, margin=0.05):
            pairs.append((d, rho))
    return pairs


def test_generic_equals_closed_form_at_200_random_pairs():
    pairs = _random_pairs(200)
    assert len(pairs) >= 200
    worst = 0.0
    cache = {}
    for d, rho in pairs:
        r = cache.get(d) or cache.setdefault(d, pkm.load_design(d))
        q = r.forward(rho)
        C = forward_c(d, rho[0], rho[1])
        g2, g3 = gammas(d, rho[0], rho[1], C)
        worst = max(worst, float(np.max(np.abs(r.jacobian(q) - J_op(d.gamma1, g2, g3)))))
    assert worst <= 1e-9, worst


def _tool_on_table(robot, rho, seed):
    q = robot.forward(rho, seed=seed)
    return robot.frame_position(q, "tool", "table")


def test_generic_equals_finite_differences_of_closed_loop_fk(assisted):
    h = 1e-6
    for rho in sample_working_configurations(assisted.design, 20, rng, margin=0.1):
        q = assisted.forward(rho)
        J = assisted.jacobian(q, rows="xyz")
        cols = []
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            if not (assisted.lower[k] <= rho[k] - h and rho[k] + h <= assisted.upper[k]):
                continue
            cols.append((k, (_tool_on_table(assisted, rho + e, q) - _tool_on_table(assisted, rho - e, q)) / (2 * h)))
        for k, col in cols:
            np.testing.assert_allclose(J[:, k], col, atol=1e-7)
        assert abs(J[2]).max() < 1e-14  # planar motion


def test_world_reference_and_orthoglide(assisted, orthoglide):
    rho = [0.8, 0.7, 0.4]
    q = assisted.forward(rho)
    Jw = assisted.jacobian(q, reference="world")
    # in the world, C moves with the sliders only: the rho3 column is zero
    np.testing.assert_allclose(Jw[:, 2], 0.0, atol=1e-14)
    R = np.array([[math.sin(math.pi / 4), math.cos(math.pi / 4)], [-math.cos(math.pi / 4), math.sin(math.pi / 4)]])
    np.testing.assert_allclose(R.T @ Jw[:, :2], assisted.jacobian(q)[:, :2], atol=1e-12)
    qo = orthoglide.forward(rho[:2])
    np.testing.assert_allclose(orthoglide.jacobian(qo), assisted.jacobian(q)[:, :2], atol=1e-12)


def test_full_twist_rows(assisted):
    q = assisted.forward([0.8, 0.7, 0.4])
    Jf = assisted.jacobian(q, rows="full")
    assert Jf.shape == (6, 3)
    np.testing.assert_allclose(Jf[:2], assisted.jacobian(q), atol=1e-14)
    np.testing.assert_allclose(Jf[2:5], 0.0, atol=1e-14)  # planar: no z, no roll/pitch


def test_rotation_rate_of_the_tool_by_finite_differences(assisted):
    """The angular row of the full twist is d(angle of AC)/d(rho)."""
    rho = np.array([0.8, 0.7, 0.4])
    q = assisted.forward(rho)
    Jf = assisted.jacobian(q, rows="full")
    h = 1e-6
    for k in range(2):
        e = np.zeros(3)
        e[k] = h
        dq = (assisted.forward(rho + e, seed=q) - assisted.forward(rho - e, seed=q)) / (2 * h)
        assert Jf[5, k] == pytest.approx(dq[1], abs=1e-7)  # tool yaw = joint_A angle (+ const)


def _closed_q(d, rho1, rho2, C):
    """Full configuration of the bundled assets' tree placing C (world) for sliders rho1, rho2."""
    from pkm.paper.frames import slider_axes_world
    from pkm.paper.seed import _signed_angle

    r1, r2, _ = slider_axes_world(d)
    q = np.zeros(5)
    q[[0, 2]] = rho1, rho2
    q[1] = _signed_angle(-r1, C - rho1 * r1)
    q[3] = _signed_angle(-r2, C - rho2 * r2)
    return q


def test_parallel_singularity_raises(assisted):
    """Links AC and BC aligned (|AB| = 2L, C the midpoint): J_op does not exist."""
    from pkm.paper.frames import slider_axes_world

    d = assisted.design
    r1, r2, _ = slider_axes_world(d)
    rho1 = 1.2
    rho2 = math.sqrt(4 - rho1**2)  # orthogonal slider axes: |AB|^2 = rho1^2 + rho2^2
    q = _closed_q(d, rho1, rho2, (rho1 * r1 + rho2 * r2) / 2)
    assert np.linalg.norm(assisted.constraint_residual(q)) < 1e-12
    with pytest.raises(SingularityError, match="parallel") as e:
        assisted.jacobian(q)
    assert e.value.kind == "parallel"


def test_q_that_does_not_close_is_refused(assisted):
    q = assisted.forward([0.8, 0.7, 0.0])
    q[1] += 0.1
    with pytest.raises(UnreachableError, match="does not close"):
        assisted.jacobian(q)


def test_bad_arguments(assisted):
    q = assisted.forward([0.8, 0.7, 0.0])
    with pytest.raises(PkmError, match="unknown frame 'nope'"):
        assisted.jacobian(q, frame="nope")
    with pytest.raises(PkmError, match="rows"):
        assisted.jacobian(q, rows="xz")
    with pytest.raises(PkmError):
        assisted.jacobian(q[:3])
    q_copy = q.copy()
    assisted.jacobian(q)
    np.testing.assert_array_equal(q, q_copy)


def test_serial_singularity_gives_infinite_kappa():
    """At a serial singularity (AC perpendicular to its slider) J_op exists, kappa_o blows up,
    and the table column keeps J_op full rank. With the paper's limits (rho2 >= 0) this is
    not reachable in the working mode, so rho2 may go negative here."""
    from pkm.paper.analytic import joint_values_from_gammas

    d = pkm.Design(rho_limits=((0, 1.5), (-1.5, 1.5), (-1, 1)))
    robot = pkm.load_design(d)
    g3 = d.gamma1 - math.pi / 2  # cos(gamma1 - gamma3) = 0
    found = None
    for g2 in np.radians(np.linspace(46, 134, 89)):
        rho1, rho2 = joint_values_from_gammas(d, g2, g3)
        if 0 < rho1 < 1.5 and -1.5 < rho2 < 1.5:
            found = (float(rho1), float(rho2))
            break
    assert found, "no serial-singular configuration within the limits"
    q = robot.forward([found[0], found[1], 0.0])
    J = robot.jacobian(q)
    assert np.abs(J[:, 0]).max() < 1e-9
    assert pkm.kappa(J[:, :2]) > 1e8
    # kappa_op exists there: equal to the closed form of eqs. (11)-(13) at the same angles
    assert pkm.kappa(J) == pytest.approx(pkm.kappa(J_op(d.gamma1, g2, g3)), rel=1e-6)


def test_rotating_reference_frame_against_finite_differences():
    """The general relative-velocity path (reference frame that rotates): five-bar tool seen from prox_1."""
    from pkm.describe.fivebar import FiveBar

    r = pkm.load("fivebar")
    fb = FiveBar()
    q1, q2 = 1.9, 1.2
    P = fb.forward(q1, q2, +1)
    p1, p2 = fb.passive_angles(q1, q2, P)
    q = r.forward([q1, q2], seed=[q1, p1, q2, p2])
    J = r.jacobian(q, frame="tool", reference="prox_1", rows="full")
    h = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        qp = r.forward(np.array([q1, q2]) + e, seed=q)
        qm = r.forward(np.array([q1, q2]) - e, seed=q)
        fd = (r.frame_position(qp, "tool", "prox_1") - r.frame_position(qm, "tool", "prox_1")) / (2 * h)
        np.testing.assert_allclose(J[:3, k], fd, atol=1e-7)
    # relative rotation rate about z: d(angle of dist_1 relative to prox_1)/dq = dp1/dq
    dp = (r.forward([q1 + h, q2], seed=q)[1] - r.forward([q1 - h, q2], seed=q)[1]) / (2 * h)
    assert J[5, 0] == pytest.approx(dp, abs=1e-7)


# -- generic closed-loop Jacobian (issue 11, issue 13) ------------------------------------------------------

import subprocess  # noqa: E402
import sys  # noqa: E402

import pinocchio as pin  # noqa: E402

from pkm.paper.batch import generic_jacobians  # noqa: E402

from . import closed_fixtures as F  # noqa: E402


def _fixture(tmp_path, name, *args):
    return F.load(tmp_path, name, *args)


def _fd_check(robot, a, frame, reference, base_pose=None, h=1e-5, atol=1e-6):
    a = np.asarray(a, float)
    q0 = robot.forward(a, base_pose=base_pose)
    J = robot.jacobian(q0, frame=frame, reference=reference, rows="xyz")
    for k in range(a.size):
        e = np.zeros(a.size)
        e[k] = h
        plus = robot.frame_position(robot.forward(a + e, seed=q0, base_pose=base_pose), frame, reference)
        minus = robot.frame_position(robot.forward(a - e, seed=q0, base_pose=base_pose), frame, reference)
        np.testing.assert_allclose(J[:, k], (plus - minus) / (2 * h), atol=atol)
    return J


@pytest.mark.parametrize(
    "name, frame, reference",
    [
        ("coaxial_fivebar", "end_1", "world"),
        ("coaxial_fivebar", "dist_2", "prox_1"),
        ("rssr", "rocker_tip", "world"),
        ("rssr", "rod_end", "crank"),
        ("floating_fourbar_mjcf", "coupler_end", "base"),
        ("floating_leg_mjcf", "foot", "pelvis"),
    ],
)
def test_fixture_jacobians_equal_central_differences_of_forward(tmp_path, name, frame, reference):
    robot = _fixture(tmp_path, name)
    for a in (np.zeros(len(robot.actuated)), np.full(len(robot.actuated), 0.1)):
        _fd_check(robot, a, frame, reference)


def test_idle_motions_never_raise_and_give_the_minimum_norm_rates(tmp_path):
    robot = _fixture(tmp_path, "coaxial_fivebar")
    q = robot.forward([0.2, 0.4])
    J = robot.jacobian(q, frame="end_1", reference="world", rows="full")  # on the idly spinning body
    assert J.shape == (6, 2) and np.isfinite(J).all()
    Q = np.array([q, robot.forward([0.3, 0.1])])
    np.testing.assert_allclose(generic_jacobians(robot, Q, "end_1", "world", "full")[0], J, atol=1e-12)


def test_parallel_singularity_with_idle_motions_still_raises(tmp_path):
    """Coaxial five-bar with the distal links stretched in line (|E1 E2| = 2 l2): one more
    passive motion than the idle one, and it moves the tip."""
    robot = _fixture(tmp_path, "coaxial_fivebar")
    from pkm.describe.fivebar import FiveBar

    fb = FiveBar()
    # elbows 1.6 m apart: q1 = pi (E1 = (-0.85, 0)), q2 = 0 (E2 = (0.85, 0)) is 1.7; solve for q2
    q1 = math.pi
    e1 = np.array([-fb.d / 2 - fb.l1, 0.0])
    c = fb.d / 2 - e1[0]
    # |(d/2 + l1 cos q2) - e1x, l1 sin q2| = 2 l2
    cosq = ((2 * fb.l2) ** 2 - c**2 - fb.l1**2) / (2 * c * fb.l1)
    q2 = math.acos(cosq)
    e2 = np.array([fb.d / 2 + fb.l1 * math.cos(q2), fb.l1 * math.sin(q2)])
    P = (e1 + e2) / 2
    a1 = math.atan2(P[1] - e1[1], P[0] - e1[0])
    a2 = math.atan2(P[1] - e2[1], P[0] - e2[0])
    q = np.array([q1, a1 - q1, 0.0, q2, a2 - q2, a1 - a2])
    assert np.linalg.norm(robot.constraint_residual(q)) < 1e-12
    with pytest.raises(SingularityError, match="parallel"):
        robot.jacobian(q, frame="end_1", reference="world", rows="xy")
    with pytest.raises(SingularityError, match="configuration 1"):
        generic_jacobians(robot, np.array([robot.forward([0.2, 0.4]), q]), "end_1", "world", "xy")


def test_floating_base_pose_does_not_change_body_relative_jacobians(tmp_path):
    robot = _fixture(tmp_path, "floating_leg_mjcf")
    M = pin.SE3(pin.rpy.rpyToMatrix(0.4, 0.3, -1.2), np.array([3.0, -1.0, 2.0]))
    J0 = _fd_check(robot, [0.1, -0.2], "foot", "pelvis")
    J1 = _fd_check(robot, [0.1, -0.2], "foot", "pelvis", base_pose=M)
    np.testing.assert_allclose(J0, J1, atol=1e-10)
    Jw = _fd_check(robot, [0.1, -0.2], "foot", "world", base_pose=M)
    np.testing.assert_allclose(Jw, M.rotation @ J0, atol=1e-9)  # in the world: the base's rotation


def test_one_dof_robot(tmp_path):
    urdf = (
        '<robot name="pendulum"><link name="base"/><link name="arm"/><link name="tip"/>'
        '<joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        '<joint name="tip_joint" type="fixed"><parent link="arm"/><child link="tip"/>'
        '<origin xyz="0.5 0 0"/></joint></robot>'
    )
    p = tmp_path / "pendulum.urdf"
    p.write_text(urdf)
    r = pkm.load(p)
    assert r.model.nv == 1 and r.mobility == 1
    q = r.forward([0.3])
    J = r.jacobian(q, frame="tip", reference="world", rows="full")
    np.testing.assert_allclose(J[:, 0], [-0.5 * math.sin(0.3), 0.5 * math.cos(0.3), 0, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(generic_jacobians(r, [q], "tip", "world", "full")[0], J, atol=1e-12)


def test_robot_without_joints_is_refused_before_pinocchio(tmp_path):
    """Pinocchio segfaults in computeJointJacobians of a model without joints: run in a child."""
    p = tmp_path / "r.urdf"
    p.write_text('<robot name="r"><link name="a"/></robot>')
    code = (
        "import pkm, sys\n"
        f"r = pkm.load({str(p)!r})\n"
        "q = r.forward([])\n"
        "try:\n"
        "    r.jacobian(q, frame='a', reference='world')\n"
        "except pkm.PkmError as e:\n"
        "    print('PkmError', e)\n"
        "try:\n"
        "    pkm.batch.generic_jacobians(r, [q], 'a', 'world')\n"
        "except pkm.PkmError as e:\n"
        "    print('PkmError', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.count("PkmError") == 2 and "no joints" in out.stdout


@pytest.mark.parametrize(
    "kw",
    [
        {"rows": ["q"]},
        {"rows": "xq"},
        {"rows": ""},
        {"rows": ["x", "x"]},
        {"rows": 3},
        {"frame": ["tool"]},
        {"frame": 3},
        {"reference": ["table"]},
    ],
)
def test_bad_frames_and_rows_are_pkm_errors(assisted, kw):
    q = assisted.forward([0.8, 0.7, 0.0])
    with pytest.raises(PkmError):
        assisted.jacobian(q, **kw)
    with pytest.raises(PkmError):
        generic_jacobians(assisted, [q], **kw)


def test_complex_configuration_refused(assisted):
    q = assisted.forward([0.8, 0.7, 0.0])
    with pytest.raises(PkmError, match="complex"):
        assisted.jacobian(q + 0j)
    with pytest.raises(PkmError, match="complex"):
        generic_jacobians(assisted, [q + 1e-9j])


def test_long_user_input_is_not_echoed_in_full(assisted):
    q = assisted.forward([0.8, 0.7, 0.0])
    with pytest.raises(PkmError) as e:
        assisted.jacobian(q, frame="x" * 100000)
    assert len(str(e.value)) < 2000


def test_fast_two_passive_jacobian_is_the_general_one(assisted):
    """The shortcut of two-passive robots (_fast2, also taken by robot.jacobian itself)
    gives the general path's numbers, up to the rounding of sums taken in another order."""
    from pkm.core import jacobian as jm

    rng = np.random.default_rng(5)
    b = assisted.buffers()
    for reference, rows in (("table", "xy"), ("world", "xyz"), ("world", "full")):
        plan = jm._plan(assisted, b, "tool", reference, rows)
        assert plan.fast is not None
        for _ in range(20):
            q = assisted.forward([rng.uniform(0.5, 1.2), rng.uniform(0.5, 1.2), rng.uniform(-1, 1)])
            ref = jm._core(assisted, b, plan, q)
            np.testing.assert_allclose(jm._fast2(assisted, b, plan, q), ref, rtol=0, atol=1e-15)
            np.testing.assert_allclose(assisted.jacobian(q, "tool", reference, rows), ref, rtol=0, atol=1e-15)


def test_parallel_singularity_raises_only_for_frames_it_moves():
    """Bundled five-bar with the distal links stretched in line (|E1 E2| = 2 l2): the tool's velocity
    is not determined by the actuators, but an elbow's is (E_i = O_i + l1 (cos q_i, sin q_i), so
    dE_i/dq_i = l1 (-sin q_i, cos q_i)), and a proximal link's rotation is q_i's: those frames
    keep their Jacobians. The distal link's orientation (the singular direction) is undetermined."""
    from pkm.describe.fivebar import FiveBar

    fb, robot = FiveBar(), pkm.load("fivebar")
    q1 = math.pi
    e1 = np.array([-fb.d / 2 - fb.l1, 0.0])
    c = fb.d / 2 - e1[0]
    q2 = math.acos(((2 * fb.l2) ** 2 - c**2 - fb.l1**2) / (2 * c * fb.l1))
    e2 = np.array([fb.d / 2 + fb.l1 * math.cos(q2), fb.l1 * math.sin(q2)])
    P = (e1 + e2) / 2
    a1 = math.atan2(P[1] - e1[1], P[0] - e1[0])
    a2 = math.atan2(P[1] - e2[1], P[0] - e2[0])
    q = np.array([q1, a1 - q1, q2, a2 - q2])  # tree order: q1, p1, q2, p2
    assert np.linalg.norm(robot.constraint_residual(q)) < 1e-12
    for frame in ("tool", "tip_2"):
        with pytest.raises(SingularityError, match="parallel"):
            robot.jacobian(q, frame=frame, reference="world", rows="xy")
    with pytest.raises(SingularityError, match="parallel"):
        robot.jacobian(q, frame="dist_1", reference="world", rows="full")  # its rotation q1 + p1
    J1 = robot.jacobian(q, frame="dist_1", reference="world", rows="xy")  # origin at the elbow E1
    np.testing.assert_allclose(J1, [[-fb.l1 * math.sin(q1), 0.0], [fb.l1 * math.cos(q1), 0.0]], atol=1e-12)
    J2 = robot.jacobian(q, frame="dist_2", reference="world", rows="xy")
    np.testing.assert_allclose(J2, [[0.0, -fb.l1 * math.sin(q2)], [0.0, fb.l1 * math.cos(q2)]], atol=1e-12)
    Jp = robot.jacobian(q, frame="prox_1", reference="world", rows="full")  # angular z = q1 rate
    np.testing.assert_allclose(Jp, [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0], [1, 0]], atol=1e-12)


def test_idle_spin_is_resolved_by_the_minimum_norm_rates(tmp_path):
    """Coaxial five-bar: the '6d' closure asks q1 + p1 + e1 = q2 + p2 + e2 (absolute angles about z), and
    p1, p2 are fixed by the five-bar, so only e1' - e2' = c is determined (the idle motion: e1, e2 together).
    The minimum-norm rates are e1' = c / 2 = -e2': end_1 turns at the mean of the two distal links' rates.
    Any other resolution (e.g. e2' = 0) turns it at dist_2's rate instead."""
    robot = _fixture(tmp_path, "coaxial_fivebar")
    for a in ([0.2, 0.4], [1.9, 1.2]):
        q = robot.forward(a)
        J_end = robot.jacobian(q, frame="end_1", reference="world", rows="full")
        J_d1, J_d2 = (robot.jacobian(q, frame=f, reference="world", rows="full") for f in ("dist_1", "dist_2"))
        assert np.abs(J_d1[5] - J_d2[5]).max() > 0.1  # the mean differs from either link's rate
        np.testing.assert_allclose(J_end[5], (J_d1[5] + J_d2[5]) / 2, atol=1e-9)
        np.testing.assert_allclose(J_end[3:5], 0.0, atol=1e-12)  # planar: no rotation about x or y


@pytest.mark.parametrize("rows", ["x,y,rz", "rz y", ("x", "rz"), ["z", "x"], "X, Y", "xyz", "full"])
def test_rows_take_every_spelling_of_the_task_vocabulary(assisted, rows):
    """Any spelling of pkm.core.task.parse_axes selects those rows of the full twist,
    in that order (on a fast-path robot and through the general path)."""
    from pkm.core.task import axis_indices

    q = assisted.forward([0.8, 0.7, 0.1])
    sel = list(axis_indices(rows))
    for reference in ("table", "world", "link_BC"):
        full = assisted.jacobian(q, reference=reference, rows="full")
        np.testing.assert_allclose(assisted.jacobian(q, reference=reference, rows=rows), full[sel], rtol=0, atol=1e-14)
        np.testing.assert_allclose(
            generic_jacobians(assisted, [q], reference=reference, rows=rows)[0], full[sel], atol=1e-14
        )


@pytest.mark.parametrize("name", ["fivebar", "assisted_pkm"])
def test_jacobians_default_to_the_robots_task_as_jacobian_does(name):
    robot = pkm.load(name)
    a = 0.5 * (robot.lower + robot.upper)
    Q = np.array([robot.forward(a), robot.forward(a + 0.05 * (robot.upper - robot.lower))])
    J = robot.jacobians(Q)
    assert J.shape == (2, len(robot.task.axes), len(robot.actuated))
    for k in range(2):
        np.testing.assert_array_equal(J[k], robot.jacobian(Q[k]))


def test_first_jacobian_of_a_fresh_robot_is_right(tmp_path):
    """The first Jacobian of a freshly loaded robot, at a configuration solved without the
    Python forward solver (so the robot's passive plan is made inside the Jacobian call):
    the analytic Delta Jacobian of tests/tool_fixtures.py. The plan's sampling once placed
    this thread's Pinocchio data at its sample configurations, between the closure solve
    and the frame Jacobian, so the first call returned the frame Jacobian of a sample."""
    import tests.tool_fixtures as fx

    path = fx.write(tmp_path, "delta", fx.delta())
    for qa in ([0.0, 0.0, 0.0], [0.2, -0.1, 0.3]):
        robot = pkm.load(path)
        solved = pkm.load(path).forward(qa)  # another robot solves: this one has made no plan yet
        assert "_passive_plan" not in robot.__dict__
        J = robot.jacobian(solved, frame="effector", reference="world", rows="xyz")
        np.testing.assert_allclose(J, fx.delta_jacobian(qa), rtol=0, atol=1e-10)
