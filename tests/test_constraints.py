"""The stacked constraint evaluator: every row, exact Jacobians ('3d' and '6d', near pi too)."""

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

import pkm
from pkm.core.constraints import ConstraintStack
from pkm.errors import ClosureSpecError, PkmWarning, UnreachableError

from . import closed_fixtures as F

rng = np.random.default_rng(7)


def _load(tmp_path, name, *args):
    urdf, side = getattr(F, name)(*args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return pkm.load(F.write(tmp_path, name, urdf, side))


def _central(robot, q, h=1e-6):
    """Central differences of the residual along each velocity direction (pin.integrate)."""
    cols = []
    for k in range(robot.model.nv):
        v = np.zeros(robot.model.nv)
        v[k] = h
        cols.append(
            (
                robot.constraint_residual(pin.integrate(robot.model, q, v))
                - robot.constraint_residual(pin.integrate(robot.model, q, -v))
            )
            / (2 * h)
        )
    return np.column_stack(cols)


def _random_q(robot, spread=1.0):
    v = rng.uniform(-spread, spread, robot.model.nv)
    return pin.integrate(robot.model, pin.neutral(robot.model), v)


@pytest.mark.parametrize("name", ["coaxial_fivebar", "rssr", "gap_fivebar"])
def test_exact_jacobian_equals_central_differences_away_from_closure(tmp_path, name):
    robot = _load(tmp_path, name)
    for _ in range(5):
        q = _random_q(robot, 2.0)
        r = robot.constraint_residual(q)
        assert r.shape == (robot.residual_size,) and np.linalg.norm(r) > 1e-3  # far from closure
        np.testing.assert_allclose(robot.constraint_jacobian(q), _central(robot, q), atol=1e-6)


def test_six_d_rows_are_log6_of_the_relative_pose_and_exact_near_pi(tmp_path):
    robot = _load(tmp_path, "coaxial_fivebar")
    m = robot.model
    ids = [m.getFrameId(n) for n in ("end_1", "end_2")]
    for gap in (1e-3, 1e-2, 0.3):  # relative rotation pi - gap
        q = robot.forward([0.1, 0.2])
        q[m.joints[m.getJointId("e2")].idx_q] += math.pi - gap
        data = m.createData()
        pin.framesForwardKinematics(m, data, q)
        rel = data.oMf[ids[0]].inverse() * data.oMf[ids[1]]
        r = robot.constraint_residual(q)
        np.testing.assert_allclose(r, pin.log6(rel).vector, atol=1e-12)
        assert np.linalg.norm(r[3:]) == pytest.approx(math.pi - gap, abs=1e-9)
        # h = 1e-4: Pinocchio's log3 loses ~1e-12 of precision near pi, too much for h = 1e-6
        np.testing.assert_allclose(robot.constraint_jacobian(q), _central(robot, q, h=1e-4), atol=1e-6)


def test_no_row_is_skipped_the_out_of_plane_gap(tmp_path):
    robot = _load(tmp_path, "gap_fivebar")
    assert robot.residual_size == 3 and list(robot.constraint_rows) == [0, 1]  # z row of J is zero here...
    for _ in range(5):
        assert robot.constraint_residual(_random_q(robot))[2] == pytest.approx(
            0.1, abs=1e-12
        )  # ...not of r (tip_2 in the tool frame)
    for a in ([0.0, 0.0], [0.3, 0.5], [1.0, 1.2]):
        with pytest.raises(UnreachableError, match="cannot close"):
            robot.forward(a)
    with pytest.raises(UnreachableError):  # nor a configuration closed in the plane only
        q = pkm.load("fivebar").forward([0.3, 0.5])
        robot.jacobian(q, frame="tool", reference="world")


def test_residual_every_row_of_every_closure(assisted, tmp_path):
    robot = _load(tmp_path, "coaxial_fivebar")
    assert robot.residual_size == 6 and robot.constraints.kinds == ("6d",)
    assert assisted.residual_size == 3 and assisted.constraints.kinds == ("3d",)
    q = assisted.forward([0.8, 0.9, 0.1])
    assert np.linalg.norm(assisted.constraint_residual(q)) <= 1e-10


def test_unsupported_constraint_model_is_refused():
    r = pkm.load("fivebar")
    m = r.model
    rigid = pin.RigidConstraintModel(
        pin.ContactType.CONTACT_3D, m, 2, pin.SE3.Identity(), 4, pin.SE3.Identity(), pin.ReferenceFrame.LOCAL
    )
    with pytest.raises(ClosureSpecError, match="RigidConstraintModel"):
        ConstraintStack(m, [rigid])


def test_residual_inputs_validated(assisted):
    with pytest.raises(pkm.PkmError, match="complex"):
        assisted.constraint_residual(np.zeros(5) + 1j)
    with pytest.raises(pkm.PkmError, match="nq = 5"):
        assisted.constraint_jacobian([0.0] * 3)


def test_batch_constraint_jacobians_equal_central_differences_and_validate(tmp_path):
    robot = _load(tmp_path, "rssr")
    Q = np.array([_random_q(robot, 2.0) for _ in range(4)])
    J = robot.constraint_jacobians(Q)
    assert J.shape == (4, robot.residual_size, robot.model.nv)
    for k in range(4):  # the derivative, independently (central differences of the residual)
        np.testing.assert_allclose(J[k], _central(robot, Q[k]), atol=1e-6)
    with pytest.raises(pkm.PkmError, match="shape"):
        robot.constraint_jacobians(Q[0])
    bad = Q.copy()
    bad[2, 0] = np.nan
    with pytest.raises(pkm.PkmError, match="configuration 2"):
        robot.constraint_jacobians(bad)


def test_batch_frame_positions_are_the_placements_in_the_reference(assisted):
    Q = np.array([assisted.forward([0.8, 0.9, r3]) for r3 in (-0.5, 0.0, 0.4)])
    P = assisted.frame_positions(Q, "tool", "table")
    m, d = assisted.model, assisted.model.createData()
    for k in range(3):  # independently: Pinocchio's placements, the tool's in the table's frame
        pin.framesForwardKinematics(m, d, Q[k])
        np.testing.assert_allclose(
            P[k], (d.oMf[m.getFrameId("table")].inverse() * d.oMf[m.getFrameId("tool")]).translation, atol=1e-12
        )
    np.testing.assert_allclose(assisted.frame_positions(Q)[:, 2], 0.0, atol=1e-12)  # world: the planar tool
    with pytest.raises(pkm.PkmError, match="unknown frame"):
        assisted.frame_positions(Q, "nope")
