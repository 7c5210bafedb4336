"""The community's reference robots (../shared/robots): load, mobility, closure, Jacobian.

Ground truth from shared/robots/README.md (an independent implementation on Pinocchio
4.1). Skipped, saying so, when the folder is absent (CI has shared/ beside the clone).
"""

import warnings
from pathlib import Path

import numpy as np
import pytest

import pkm
from pkm.errors import PkmWarning

ROBOTS = Path(__file__).resolve().parents[1].parent / "shared" / "robots"

#: name: (nq, nv, constraint rows, rank at closure, mobility, motors, idle, effector frame)
TRUTH = {
    "5bar_linkage": (6, 6, 6, 3, 3, 2, 1, "effector"),
    "robot_delta": (14, 14, 18, 9, 5, 2, 3, "effector"),
    "cassie_like": (19, 19, 12, 12, 7, 5, 2, "foot"),
    "digit_like_2legs_6D": (48, 48, 36, 36, 12, 12, 0, "foot"),
}

pytestmark = pytest.mark.skipif(not ROBOTS.is_dir(), reason=f"community robots not found at {ROBOTS}")

_cache = {}


def _load(name):
    if name not in _cache:
        folder = ROBOTS / name
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always", PkmWarning)
            robot = pkm.load(folder / "robot.urdf", closures=folder / "robot.yaml", package_dirs=str(folder))
        _cache[name] = robot, [w for w in seen if issubclass(w.category, PkmWarning)]
    return _cache[name]


def _offsets(n):
    rng = np.random.default_rng(n)
    return [np.zeros(n), np.full(n, 0.05), np.full(n, -0.1), rng.uniform(-0.1, 0.1, n)]


@pytest.mark.parametrize("name", list(TRUTH))
def test_loads_with_the_readme_mobility_and_idle_motions(name):
    nq, nv, rows, rank, mobility, motors, idle, _ = TRUTH[name]
    robot, seen = _load(name)
    info = robot.mobility_info
    assert (robot.model.nq, robot.model.nv, robot.residual_size) == (nq, nv, rows)
    assert (info.rank, robot.mobility, len(robot.actuated), info.idle) == (rank, mobility, motors, idle)
    assert info.closed and info.dependent == () and info.uncontrolled == 0
    idle_warnings = [w for w in seen if "idle motion" in str(w.message)]
    assert len(idle_warnings) == (1 if idle else 0)
    if idle:
        for joint in info.idle_joints:
            assert joint in str(idle_warnings[0].message)


@pytest.mark.parametrize("name", list(TRUTH))
def test_closes_from_the_neutral_configuration_at_zero_and_small_offsets(name):
    robot, _ = _load(name)
    for a in _offsets(len(robot.actuated)):
        q = robot.forward(a)
        assert np.linalg.norm(robot.constraint_residual(q)) <= 1e-10
        np.testing.assert_array_equal(q[robot.actuated_idx_q], a)


@pytest.mark.parametrize("name", list(TRUTH))
def test_effector_jacobian_equals_central_differences_of_forward(name):
    robot, _ = _load(name)
    frame = TRUTH[name][-1]
    h = 1e-5
    for a in _offsets(len(robot.actuated))[:2]:
        q0 = robot.forward(a)
        J = robot.jacobian(q0, frame=frame, reference="world", rows="xyz")
        assert J.shape == (3, len(robot.actuated))
        for k in range(len(robot.actuated)):
            e = np.zeros(len(robot.actuated))
            e[k] = h
            plus = robot.frame_position(robot.forward(a + e, seed=q0), frame)
            minus = robot.frame_position(robot.forward(a - e, seed=q0), frame)
            np.testing.assert_allclose(J[:, k], (plus - minus) / (2 * h), atol=1e-6)
