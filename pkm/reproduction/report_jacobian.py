"""J_op at one configuration of the paper's machine, by either method, as plain data.

Used by ``pkm-kinematics jacobian``; also handy from Python.
"""

from __future__ import annotations

import math

import numpy as np

from pkm.describe.bundled import load, load_design
from pkm.errors import PkmError
from pkm.paper.analytic import forward_c, gammas
from pkm.paper.closed_form import J_op as J_op_closed
from pkm.paper.closed_form import kappa
from pkm.paper.design import Design
from pkm.paper.frames import world_to_table
from pkm.paper.robot import pose_angles

__all__ = ["METHODS", "jacobian_report"]

METHODS = ("generic", "closed_form")


def jacobian_report(design: Design, rho, method: str = "generic") -> dict:
    """J_op, kappa_op, kappa_o, pose angles and configuration at slider values rho.

    Args:
        design: The design (with table).
        rho: (rho1, rho2, rho3), m.
        method: ``"generic"`` (Pinocchio constraint Jacobians) or
            ``"closed_form"`` (eq. 13).

    Returns:
        dict with ``J_op`` (2x3 list), ``kappa_op``, ``kappa_o``, ``rho`` (m),
        ``gamma_deg`` [gamma1, gamma2, gamma3], ``c_world`` (m), ``c_table``
        (m), ``q`` (full configuration, generic only) and ``method``.

    Raises:
        PkmError: bad input; its subclasses JointLimitError (a value outside the
            limits), UnreachableError (the loop does not close) and SingularityError.
    """
    if not isinstance(method, str) or method not in METHODS:
        raise PkmError(f"method must be one of {', '.join(METHODS)}, got {str(method)[:40]!r}")
    if not isinstance(design, Design):
        raise PkmError(f"design must be a pkm Design, got {type(design).__name__}")
    robot = load("assisted_pkm") if design == Design() else load_design(design)
    a = robot.check_actuated(rho)
    out = {"method": method, "rho": a.tolist()}
    if method == "generic":
        q = robot.forward(a)
        J = robot.jacobian(q)
        C = robot.frame_position(q, "tool", "world")[:2]
        out["q"] = q.tolist()
        out["c_table"] = robot.frame_position(q, "tool", "table")[:2].tolist()
        g2, g3 = pose_angles(robot, q)  # the robot carries the design (a PaperRobot)
    else:
        C = forward_c(design, a[0], a[1])
        g2, g3 = (float(v) for v in gammas(design, a[0], a[1], C))
    if method == "closed_form":
        J = J_op_closed(design.gamma1, g2, g3)  # SingularityError at a parallel singularity
        out["c_table"] = world_to_table(design, C, a[2]).tolist()
    out.update(
        J_op=np.asarray(J).tolist(),
        kappa_op=kappa(J),
        kappa_o=kappa(np.asarray(J)[:, :2]),
        gamma_deg=[design.gamma1_deg, math.degrees(g2), math.degrees(g3)],
        c_world=np.asarray(C).tolist(),
    )
    return out
