"""pkm.paper.robot: the paper's machine as a loaded robot. Its default task is point C in the table
frame with rows xy (J_op), or the rows its sidecar declares (``rows:``); each checked against the
generic core robot of the same files (no paper layer) and the closed form of J_op (eq. 13)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import yaml

import pkm
from pkm.core.loader import load_urdf
from pkm.core.robot import ClosedLoopRobot
from pkm.core.task import Task
from pkm.describe.urdf_gen import sidecar_text, urdf_text
from pkm.paper import closed_form as cf
from pkm.paper.design import Design
from pkm.paper.robot import PaperRobot

DESIGN = Design.from_degrees(40.0, 50.0)
RHOS = ([0.8, 0.9, 0.1], [1.0, 0.6, -0.4], [0.7, 0.75, 0.3])
#: rows of the task -> indices into the rows (x, y, z) of C's velocity; J_op holds x, y, and z is 0 (planar)
CASES = {None: (0, 1), "xyz": (0, 1, 2), "x": (0,), "y,x": (1, 0)}


def _sidecar(rows) -> dict:
    doc = yaml.safe_load(sidecar_text(DESIGN))
    if rows is not None:
        doc["rows"] = rows
    return doc


def _j_op_xyz(robot, q) -> np.ndarray:
    """J_op of the closed form at q's pose angles with a zero z row (3 x 3, m/s per m/s)."""
    g2, g3 = robot.pose_angles(q)
    return np.vstack([cf.J_op(DESIGN.gamma1, g2, g3), np.zeros((1, 3))])


@pytest.mark.parametrize("rows", list(CASES))
def test_the_task_rows_are_the_sidecars_else_xy(rows):
    side = _sidecar(rows)
    robot = pkm.load(urdf_text(DESIGN), closures=side)
    generic = load_urdf(urdf_text(DESIGN), closures=side)
    assert isinstance(robot, PaperRobot) and type(generic) is ClosedLoopRobot
    axes = tuple("xyz"[i] for i in CASES[rows])
    assert robot.task == Task("tool", "table", axes)
    assert pickle.loads(pickle.dumps(robot)).task == robot.task
    for rho in RHOS:
        q = robot.forward(rho)
        J = robot.jacobian(q)
        assert J.shape == (len(axes), 3)
        qg = generic.forward(rho, seed=q)
        np.testing.assert_allclose(qg, q, atol=1e-10)
        np.testing.assert_allclose(J, generic.jacobian(qg, frame="tool", reference="table", rows=axes), atol=1e-12)
        np.testing.assert_allclose(J, _j_op_xyz(robot, q)[list(CASES[rows])], atol=1e-10)


def test_the_bundled_machine_keeps_j_op():
    robot = pkm.load("assisted_pkm")
    assert robot.spec.rows is None and robot.task == Task("tool", "table", ("x", "y"))
