"""The generic closed-loop core: closure sidecars, loading, the robot, constraints,
forward kinematics and the closed-loop Jacobian. It knows nothing of the paper's machine."""

from __future__ import annotations

__all__ = ["forward", "jacobian", "loader", "robot", "sidecar"]
