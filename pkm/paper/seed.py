"""The paper machine's default seed for forward kinematics: its working mode.

Given to each robot of the paper's machine when it is loaded (its ``seed_function``,
set by :class:`pkm.paper.robot.PaperRobot`), so ``robot.forward(rho)`` on the paper's
machine starts from the analytic working-mode configuration (circle intersection with
sin(gamma2 + gamma3) > 0, docs/model.md section 2) instead of the neutral configuration.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["working_mode_seed"]


def _signed_angle(u, v) -> float:
    """Angle (rad) from planar vector u to v, in (-pi, pi]."""
    return math.atan2(u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1])


def working_mode_seed(robot, actuated: np.ndarray) -> np.ndarray | None:
    """Working-mode configuration of the paper's machine, None for any other robot.

    Args:
        robot: A loaded robot; used only when it carries a paper design, has the
            passive joints ``joint_A`` and ``joint_B`` and at least two actuators.
        actuated: Slider positions (rho1, rho2[, rho3]), m.

    Returns:
        Configuration (nq,) with the passive angles of the working mode, or None.

    Raises:
        UnreachableError: the circles of the two links do not meet.
    """
    d = getattr(robot, "design", None)
    m = robot.model
    if d is None or len(actuated) < 2 or not (m.existJointName("joint_A") and m.existJointName("joint_B")):
        return None
    import pinocchio as pin  # here: importing pkm.paper (e.g. for its Design) stays light

    from pkm.paper.analytic import forward_c
    from pkm.paper.frames import slider_axes_world

    q = pin.neutral(m)
    q[robot.actuated_idx_q] = actuated
    C = forward_c(d, actuated[0], actuated[1])
    r1, r2, _ = slider_axes_world(d)
    r4 = (C - actuated[0] * r1) / d.length
    r5 = (C - actuated[1] * r2) / d.length
    q[m.joints[m.getJointId("joint_A")].idx_q] = _signed_angle(-r1, r4)
    q[m.joints[m.getJointId("joint_B")].idx_q] = _signed_angle(-r2, r5)
    if m.existJointName("joint_C"):  # explicit revolute C (6d closure): C_link aligned with BC
        q[m.joints[m.getJointId("joint_C")].idx_q] = _signed_angle(r4, r5)
    return q
