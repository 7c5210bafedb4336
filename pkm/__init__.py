"""pkm-kinematics: kinematic design of parallel kinematic machines on Pinocchio.

Implements Moreno & Pamanes (2011), "Isotropic Design of a 2 dof Parallel
Kinematic Machine with a Translational Workpiece Table": the 2-PRR Orthoglide
with a 1-dof table, analysed through the condition number of J_op.
"""

from __future__ import annotations

from . import (
    analytic,
    batch,
    cases,
    closed_form,
    condition,
    error_study,
    errors,
    isotropy,
    planner,
    redundancy,
    singularity,
    toolpath,
    workspace,
)
from .closed_form import A_op, B_op, J_o, J_op, K_matrix, kappa
from .closures import ClosureSpec, parse_sidecar
from .design import PRESETS, Design
from .errors import (
    ClosureSpecError,
    DesignError,
    JointLimitError,
    PkmError,
    SingularityError,
    UnreachableError,
)
from .loader import load, load_design
from .robot import ClosedLoopRobot

__version__ = "0.1.0"

__all__ = [
    "A_op",
    "B_op",
    "ClosedLoopRobot",
    "ClosureSpec",
    "ClosureSpecError",
    "Design",
    "DesignError",
    "J_o",
    "J_op",
    "JointLimitError",
    "K_matrix",
    "PRESETS",
    "PkmError",
    "SingularityError",
    "UnreachableError",
    "analytic",
    "batch",
    "cases",
    "condition",
    "error_study",
    "isotropy",
    "planner",
    "redundancy",
    "singularity",
    "toolpath",
    "workspace",
    "closed_form",
    "errors",
    "kappa",
    "load",
    "load_design",
    "parse_sidecar",
]
