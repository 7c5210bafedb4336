"""Bad input to every public function, near-singular accuracy, threads, and no mutation of inputs."""

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import pkm
from pkm import JointLimitError, PkmError, SingularityError, UnreachableError
from pkm.paper.analytic import forward_c, inverse_rho, joint_values_from_gammas
from pkm.paper.closed_form import J_op, kappa

NAN, INF = float("nan"), float("inf")
WIDE = pkm.Design(rho_limits=((-3, 3), (-3, 3), (-1, 1)))


@pytest.fixture(scope="module")
def robot():
    return pkm.load("assisted_pkm")


@pytest.fixture(scope="module")
def wide():
    return pkm.load_design(WIDE)


# -- bad input ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "bad", [[NAN, 0.5, 0], [0.5, INF, 0], [0.5, 0.5], [0.5] * 4, [[0.5, 0.5, 0]] * 2, "x", None, {}]
)
def test_forward_rejects(robot, bad):
    with pytest.raises(PkmError):
        robot.forward(bad)


@pytest.mark.parametrize("rho, joint", [([1.6, 0.5, 0], "rho1"), ([0.5, -0.1, 0], "rho2"), ([0.5, 0.5, 1.01], "rho3")])
def test_out_of_limit_names_the_joint(robot, rho, joint):
    with pytest.raises(JointLimitError, match=joint):
        robot.forward(rho)


@pytest.mark.parametrize("bad", [[NAN] * 5, [0.0] * 4, [0.0] * 6, "q", [INF, 0, 0, 0, 0]])
def test_jacobian_and_frame_position_reject(robot, bad):
    with pytest.raises(PkmError):
        robot.jacobian(bad)
    with pytest.raises(PkmError):
        robot.frame_position(bad)


def test_unreachable_poses(robot):
    with pytest.raises(UnreachableError):
        robot.forward([1.5, 1.5, 0.0])
    with pytest.raises(UnreachableError):
        inverse_rho(robot.design, np.array([5.0, 5.0]))
    with pytest.raises(UnreachableError):
        pkm.paper.batch.generic_jacobians(robot, [np.array([1.0, 0.3, 1.0, 0.3, 0.0])])


@pytest.mark.parametrize(
    "call",
    [
        lambda: J_op(0.5, NAN, 0.2),
        lambda: J_op(INF, 0.1, 0.2),
        lambda: kappa([[NAN, 1], [1, 1]]),
        lambda: forward_c(pkm.Design(), NAN, 0.5),
        lambda: inverse_rho(pkm.Design(), np.array([NAN, 0.0])),
        lambda: inverse_rho(pkm.Design(), np.array([0.0, 0.0, 0.0])),
        lambda: pkm.Design.from_degrees(NAN, 45),
        lambda: pkm.Design(length=INF),
        lambda: pkm.paper.batch.kappa_map(0),
        lambda: pkm.paper.batch.forward_points(pkm.Design(), np.zeros(3)),
        lambda: pkm.analysis.redundancy.resolve_rates(J_op(0.7, 0.5, 0.5), [NAN, 0]),
        lambda: pkm.analysis.redundancy.resolve_rates(J_op(0.7, 0.5, 0.5), [1, 2, 3]),
        lambda: pkm.reproduction.error_study.error_study(np.full((2, 3), NAN)),
        lambda: pkm.reproduction.isotropy.isotropic_gamma(math.radians(10)),
        lambda: pkm.reproduction.cases.case(7),
        lambda: pkm.load("no_such_asset"),
        lambda: pkm.load("assisted_pkm", gamma1_deg=NAN),
        lambda: pkm.planning.planner.plan(
            pkm.Design(), pkm.planning.toolpath.from_description([[0, 0.3], [0.1, 0.3]]), dt=NAN
        ),
        lambda: pkm.planning.toolpath.parse_gcode("G1 X1 F100\nG81 X2\n"),
    ],
)
def test_public_functions_raise_pkm_errors(call):
    with pytest.raises(PkmError):
        call()


def test_batch_masks_instead_of_nan():
    ev = pkm.paper.batch.kappa_points(pkm.Design(), np.array([[NAN, 0.0], [0.1, 0.3], [9.0, 9.0]]))
    assert ev["inside"].tolist() == [False, True, False]
    assert np.isnan(ev["kappa_op"][~ev["inside"]]).all() and np.isfinite(ev["kappa_op"][ev["inside"]]).all()


# -- near singularities ---------------------------------------------------------------------
def _near_parallel(delta):
    """A configuration of WIDE with links nearly aligned: sin(gamma2 + gamma3) = delta."""
    g3 = math.radians(100.0)
    g2 = math.pi - g3 - math.asin(delta)  # gamma2 + gamma3 = pi - asin(delta)
    r1, r2 = joint_values_from_gammas(WIDE, g2, g3)
    return np.array([float(r1), float(r2), 0.0]), g2, g3


def _closed_q(wide, rho, g2, g3):
    """The closed configuration with these angles (C from the angles: across the singularity
    the analytic assembly-mode choice would flip)."""
    from pkm.paper.frames import slider_axes_world, table_rotation
    from pkm.paper.seed import _signed_angle

    r1, r2, _ = slider_axes_world(WIDE)
    A, B = rho[0] * r1, rho[1] * r2
    C = A + table_rotation(WIDE) @ np.array([math.sin(g3), math.cos(g3)])
    q = np.zeros(5)
    q[[0, 2, 4]] = rho
    q[1] = _signed_angle(-r1, C - A)
    q[3] = _signed_angle(-r2, C - B)
    assert np.linalg.norm(wide.constraint_residual(q)) < 1e-12
    return q


@pytest.mark.parametrize("delta", [1e-9, 1e-10, 0.0])
def test_parallel_singularity_within_1e_9_is_a_clear_error(wide, delta):
    rho, g2, g3 = _near_parallel(delta)
    q = _closed_q(wide, rho, g2, g3)
    with pytest.raises(SingularityError, match="parallel"):
        wide.jacobian(q)
    with pytest.raises(SingularityError, match="parallel"):
        pkm.paper.batch.generic_jacobians(wide, q[None])
    with pytest.raises(SingularityError, match="parallel"):
        J_op(WIDE.gamma1, g2, g3)


@pytest.mark.parametrize("delta", [1e-6, 1e-5, 1e-3])
def test_near_parallel_singularity_stays_accurate(wide, delta):
    rho, g2, g3 = _near_parallel(delta)
    q = _closed_q(wide, rho, g2, g3)
    J = wide.jacobian(q)
    Jc = J_op(WIDE.gamma1, g2, g3)
    assert np.all(np.isfinite(J))
    assert np.abs(J - Jc).max() / np.abs(Jc).max() <= 1e-6
    assert kappa(J) == pytest.approx(kappa(Jc), rel=1e-6)


@pytest.mark.parametrize("delta", [1e-9, 1e-6])
def test_near_serial_singularity(wide, delta):
    """cos(gamma1 - gamma3) = delta: J_op exists, kappa_o ~ 1/delta (inf at 0), kappa_op finite."""
    g3 = WIDE.gamma1 - math.acos(delta)
    g2 = math.radians(60)
    r1, r2 = joint_values_from_gammas(WIDE, g2, g3)
    q = wide.forward([float(r1), float(r2), 0.0])
    J = wide.jacobian(q)
    Jc = J_op(WIDE.gamma1, g2, g3)
    assert np.abs(J - Jc).max() <= 1e-9
    assert kappa(J[:, :2]) > 0.1 / delta
    # kappa_op stays finite: sqrt(lmax / lmin) of J_c J_c^T of the closed form, eigenvalues by hand
    a, b, d = Jc[0] @ Jc[0], Jc[0] @ Jc[1], Jc[1] @ Jc[1]
    root = math.sqrt((a - d) ** 2 / 4 + b * b)
    assert kappa(J) == pytest.approx(math.sqrt(((a + d) / 2 + root) / ((a + d) / 2 - root)), rel=1e-6)


# -- threads and inputs ----------------------------------------------------------------------
def test_one_robot_from_several_threads_matches_sequential(robot):
    rng = np.random.default_rng(11)
    rhos = [np.array([rng.uniform(0.6, 1.1), rng.uniform(0.6, 1.1), rng.uniform(-1, 1)]) for _ in range(200)]

    def work(rho):
        q = robot.forward(rho)
        return q, robot.jacobian(q), robot.jacobian(q, reference="world", rows="full")

    seq = [work(r) for r in rhos]
    with ThreadPoolExecutor(max_workers=4) as ex:
        par = list(ex.map(work, rhos))
    for a, b in zip(seq, par, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


def test_no_call_mutates_its_inputs(robot):
    rho = np.array([0.8, 0.9, 0.1])
    q = robot.forward(rho)
    seed = q + 0.01
    Q = np.stack([q, q])
    J = robot.jacobian(q)
    t = np.array([0.1, -0.2])
    z = np.array([0.3, 0.1, -0.2])
    C = np.array([[0.1, 0.3], [0.2, 0.2]])
    copies = [a.copy() for a in (rho, q, seed, Q, J, t, z, C)]
    robot.forward(rho, seed=seed)
    robot.jacobian(q)
    robot.frame_position(q)
    robot.constraint_residual(q)
    pkm.paper.batch.generic_jacobians(robot, Q)
    pkm.paper.batch.kappa_points(robot.design, C)
    pkm.paper.batch.inverse_points(robot.design, C, np.zeros(2))
    pkm.analysis.redundancy.resolve_rates(J, t, z)
    pkm.analysis.redundancy.hold_table_z(J, t)
    pkm.reproduction.error_study.error_study(J)
    kappa(J)
    for a, b in zip((rho, q, seed, Q, J, t, z, C), copies, strict=True):
        np.testing.assert_array_equal(a, b)
