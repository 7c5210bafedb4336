"""pkm.analysis.reach: the cell tests' mode checks.

``Reach.sign`` (the ghost solves' assembly-mode test) must be ``Reach.mode``'s sign without
its singular values: checked on closed configurations of the Delta of
tests/parallel_fixtures.py on both sides of home (warm inverse solves), where the sign is
also the one of det J_c,p the test takes from Pinocchio's constraint Jacobian itself.
"""

from __future__ import annotations

import numpy as np

from pkm.analysis.reach import Reach
from tests.parallel_fixtures import delta_robot


def test_sign_is_the_modes_sign(tmp_path):
    robot = delta_robot(tmp_path)
    reach = Reach(robot, robot.task.frame, "world", [0, 1, 2], robot.lower, robot.upper)
    x0 = robot.task_coordinates(robot.home)
    rng = np.random.default_rng(2)
    rows, pas = robot.constraint_rows, robot.passive_idx_v
    signs = set()
    for _ in range(20):
        q = robot.inverse(x0 + rng.uniform(-0.1, 0.1, 3))
        det = float(np.linalg.det(robot.constraint_jacobian(q)[np.ix_(rows, pas)]))
        assert reach.sign(q) == reach.mode(q)[0] == np.sign(det) != 0.0
        signs.add(reach.sign(q))
    assert len(signs) == 1  # one assembly mode, kept by the solves
