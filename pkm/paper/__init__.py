"""The paper's machine (Moreno & Pamanes 2011): design parameters, frames, the analytic
kinematics, the closed forms of A_op, B_op and J_op (eqs. 11-13) and their vectorized batch."""

from __future__ import annotations

__all__ = ["analytic", "batch", "closed_form", "design", "frames"]
