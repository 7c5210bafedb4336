"""pkm.core.lipschitz: the bound of how far the closure residual and the task point move.

Checked against Pinocchio's own numbers, which the bound is not computed from: the
differences of the residual (``robot.constraint_residual``) and of the frame position
(``robot.frame_position``) between random pairs of configurations in a box, and the row
sums of the constraint and frame Jacobians inside it. Lengths in m, angles in rad.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import pkm
from pkm.core.lipschitz import residual_bound
from pkm.errors import PkmWarning
from tests import closed_fixtures as cf
from tests.parallel_fixtures import delta_robot, rrr3_robot

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lipschitz")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return {
            "delta": delta_robot(tmp / "d"),  # prismatic platform joints on the lever arms
            "rrr3": rrr3_robot(tmp / "r"),
            "fivebar": pkm.load("fivebar"),
            "biglide": pkm.load(EXAMPLES / "biglide.urdf"),  # prismatic actuators
            "rssr": cf.load(tmp / "s", "rssr"),  # spatial, a ball of three revolutes
        }


def _frame(robot):
    return "tool" if robot.name == "biglide" else robot.task.frame


def _F(robot, q, frame) -> np.ndarray:
    """Every closure row and the frame's position (m), from Pinocchio."""
    return np.concatenate([robot.constraint_residual(q), robot.frame_position(q, frame, "world")])


@pytest.mark.parametrize("which", ["delta", "rrr3", "fivebar", "biglide", "rssr"])
@pytest.mark.parametrize("held", [False, True])
def test_the_residual_moves_by_at_most_L_times_the_step(robots, which, held):
    """|F(q') - F(q'')|_inf <= L |q' - q''|_inf for random pairs in boxes of 0.05-0.5 about
    random configurations, with every coordinate free and with the first actuated one held
    (the pairs then share it); the bound is not vacuous: the largest ratio seen is more than
    a fifth of L."""
    robot = robots[which]
    frame = _frame(robot)
    nv = robot.model.nv
    free = np.arange(nv)
    if held:
        free = free[free != robot.actuated_idx_v[0]]
    bound = residual_bound(robot, robot.frame_id(frame), free)
    assert bound is not None
    rng = np.random.default_rng(3)
    best = 0.0
    for k in range(60):
        q0 = robot.home + rng.uniform(-0.8, 0.8, nv)
        radius = (0.05, 0.2, 0.5)[k % 3]
        L = bound.lipschitz(q0, radius)
        for _ in range(4):
            a, b = q0.copy(), q0.copy()
            a[free] += rng.uniform(-radius, radius, free.size)
            b[free] += rng.uniform(-radius, radius, free.size)
            dq = float(np.abs(a - b).max())
            dF = float(np.abs(_F(robot, a, frame) - _F(robot, b, frame)).max())
            assert dF <= L * dq + 1e-13, (which, dF, L * dq)
            best = max(best, dF / (L * dq))
    assert best > 0.2, best  # a bound of the right size, not just a large number


@pytest.mark.parametrize("which", ["delta", "rrr3", "fivebar", "biglide", "rssr"])
def test_jacobian_row_sums_stay_below_L(robots, which):
    """Each row of [J_c; J_frame] (Pinocchio's Jacobians, world-aligned translation) has an
    absolute sum <= L at q (radius 0), the derivative form of the bound."""
    import pinocchio as pin

    robot = robots[which]
    frame = _frame(robot)
    fid = robot.frame_id(frame)
    bound = residual_bound(robot, fid)
    m = robot.model
    data = m.createData()
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = robot.home + rng.uniform(-1.5, 1.5, m.nv)
        pin.computeJointJacobians(m, data, q)
        pin.updateFramePlacements(m, data)
        Jf = pin.getFrameJacobian(m, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        J = np.vstack([robot.constraint_jacobian(q), Jf])
        assert float(np.abs(J).sum(axis=1).max()) <= bound.lipschitz(q, 0.0) * (1 + 1e-12)
        assert bound.lipschitz(q, 0.0) >= bound.floor


def test_robots_outside_the_bound_get_none(tmp_path):
    """A '6d' closure or a floating base: no bound (the caller runs the full iteration)."""
    six = cf.load(tmp_path / "c", "coaxial_fivebar")
    floating = cf.load(tmp_path / "f", "floating_fourbar_mjcf")
    assert residual_bound(six, None) is None
    assert residual_bound(floating, None) is None
