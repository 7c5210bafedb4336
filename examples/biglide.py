"""A closed-loop robot of your own: the biglide of examples/biglide.urdf + biglide.closures.yaml.

Loads the URDF (the sidecar beside it is found by name), closes the loop for a few actuator
values, and checks pkm's generic results against the biglide's analytic model:

- forward kinematics: C is the apex of the isosceles triangle on A = (-0.3 + rho1, 0) and
  B = (0.3 + rho2, 0) with legs L = 0.5 m;
- Jacobian: from |C - A| = |C - B| = L, A_c C_dot = B_c rho_dot with A_c rows (C - A)^T,
  (C - B)^T and B_c = diag((C - A)_x, (C - B)_x), so J = A_c^-1 B_c;
- isotropy: at a symmetric pose J = [[1/2, 1/2], [d/(4h), -d/(4h)]] (d = |AB|, h the height of
  C), whose columns are orthogonal and of equal norm when d = 2h, i.e. d = sqrt(2) L.

Run from the checkout: ``python examples/biglide.py``. Lengths in m.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import pkm

HERE = Path(__file__).resolve().parent
L = 0.5  # link length, m
A0, B0 = -0.3, 0.3  # carriage positions at rho = 0, m (x of base_link)


def analytic_tool(rho1: float, rho2: float) -> np.ndarray:
    """Tool point C (x, y) in m for slider positions rho1, rho2 (m), elbow-up mode."""
    a, b = A0 + rho1, B0 + rho2
    d = b - a
    return np.array([(a + b) / 2, math.sqrt(L * L - d * d / 4)])


def analytic_jacobian(rho1: float, rho2: float) -> np.ndarray:
    """d(C)/d(rho1, rho2), 2x2, from the closure equations (not from pkm)."""
    c = analytic_tool(rho1, rho2)
    ca, cb = c - np.array([A0 + rho1, 0.0]), c - np.array([B0 + rho2, 0.0])
    return np.linalg.solve(np.array([ca, cb]), np.diag([ca[0], cb[0]]))


def main() -> None:
    robot = pkm.load(HERE / "biglide.urdf")
    print(robot)
    for rho in ([0.0, 0.0], [0.1, -0.05], [-0.12, 0.14]):
        q = robot.forward(rho)
        c = robot.frame_position(q, "tool", "world")[:2]
        J = robot.jacobian(q, frame="tool", reference="world")
        err_c = np.linalg.norm(c - analytic_tool(*rho))
        err_j = np.abs(J - analytic_jacobian(*rho)).max()
        print(
            f"rho = {rho} m: C = {c.round(6).tolist()} m (|error| {err_c:.1e} m), "
            f"kappa = {pkm.kappa(J):.4f}, max |J - J_analytic| = {err_j:.1e}"
        )
        assert err_c < 1e-9 and err_j < 1e-9

    e = (math.sqrt(2) * L - (B0 - A0)) / 2  # |AB| = sqrt(2) L at rho = (-e, e)
    q = robot.forward([-e, e])
    k = pkm.kappa(robot.jacobian(q, reference="world"))
    print(f"isotropic configuration rho = ({-e:.6f}, {e:.6f}) m: kappa = {k:.4f}")
    assert abs(k - 1.0) < 1e-9


if __name__ == "__main__":
    main()
