"""pkm.analysis building blocks: the actuated grid, continuation, kappa and GCI, argument errors."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import pkm
from pkm.analysis import analyze
from pkm.analysis.conditioning import gci, kappa_of
from pkm.analysis.sampling import BOUNDARY, SOLVED, UNREACHED, actuated_grid, continuation
from pkm.describe.fivebar import fivebar_sidecar_text, fivebar_urdf_text
from pkm.errors import JointLimitError, PkmError, UnreachableError


@pytest.fixture(scope="module")
def ortho():
    return pkm.load("orthoglide_2dof")


@pytest.fixture(scope="module")
def fivebar():
    return pkm.load("fivebar")


@pytest.mark.parametrize("n, needle", [(1, "grid"), ([3], "grid"), (True, "grid"), (2.5, "grid"), ("7", "grid")])
def test_bad_resolution(ortho, n, needle):
    with pytest.raises(PkmError, match=needle):
        actuated_grid(ortho, n)


@pytest.mark.parametrize(
    "bounds, err, needle",
    [
        ({"rho7": (0, 1)}, PkmError, "unknown joint"),
        ({"rho1": (0, 2)}, JointLimitError, "rho1"),
        ({"rho1": (1, 0.5)}, PkmError, "lo < hi"),
        ({"rho1": (0, math.nan)}, PkmError, "finite"),
        ({"rho1": "ab"}, PkmError, "two numbers"),
        ([("rho1", 0, 1)], PkmError, "mapping"),
    ],
)
def test_bad_bounds(ortho, bounds, err, needle):
    with pytest.raises(err, match=needle):
        actuated_grid(ortho, 4, bounds)


def test_grid_values_and_bounds(ortho):
    g = actuated_grid(ortho, (4, 3), {"rho2": (0.3, 0.9)})
    assert g.shape == (4, 3) and g.size == 12
    np.testing.assert_allclose(g.axes[0], [0.1875, 0.5625, 0.9375, 1.3125])
    np.testing.assert_allclose(g.axes[1], [0.4, 0.6, 0.8])
    np.testing.assert_allclose(g.values()[1], [0.1875, 0.6])  # C order: last axis fastest
    assert g.cell_volume == pytest.approx(0.375 * 0.2)


def test_infinite_limits_need_bounds_naming_the_joint(tmp_path):
    urdf = re.sub(
        r'(<joint name="q2" type="revolute">.*?<limit) lower="[^"]*" upper="[^"]*"',
        r"\1",
        fivebar_urdf_text(),
        flags=re.S,
    )
    assert urdf != fivebar_urdf_text()
    (tmp_path / "fb.urdf").write_text(urdf)
    (tmp_path / "fb.closures.yaml").write_text(fivebar_sidecar_text())
    r = pkm.load(tmp_path / "fb.urdf")
    assert math.isinf(r.upper[1])
    with pytest.raises(PkmError, match="joint 'q2' has infinite limits"):
        actuated_grid(r, 5)
    g = actuated_grid(r, 5, {"q2": (0.5, 1.5)})
    assert g.upper[1] == 1.5


def test_continuation_partitions_the_samples_and_closes_every_solved_one(fivebar):
    g = actuated_grid(fivebar, 20)
    S = continuation(fivebar, g)
    assert set(np.unique(S.status)) <= {SOLVED, BOUNDARY, UNREACHED}
    c = S.counts()
    assert c["solved"] + c["boundary"] + c["unreached"] == g.size
    assert c["solved"] > 100 and c["boundary"] > 0
    assert np.all(np.isnan(S.q[~S.solved]))
    for k in np.flatnonzero(S.solved):
        q = S.q[k]
        # the closure: the two tips coincide (independent of the solver's residual)
        gap = fivebar.frame_position(q, "tool", "world") - fivebar.frame_position(q, "tip_2", "world")
        assert np.abs(gap).max() < 1e-9
        np.testing.assert_allclose(fivebar.actuated_values(q), S.actuated[k], atol=0)
    # every boundary sample has a solved neighbour (it was tried from one)
    st = S.status.reshape(g.shape)
    for i, j in zip(*np.nonzero(st == BOUNDARY), strict=True):
        nbs = [st[a, b] for a, b in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)) if 0 <= a < 20 and 0 <= b < 20]
        assert SOLVED in nbs


def test_start_is_the_sample_nearest_the_seed(fivebar):
    g = actuated_grid(fivebar, 10)
    seed = fivebar.forward([2.0, 1.1])
    S = continuation(fivebar, g, seed)
    d = np.sum((S.actuated - [2.0, 1.1]) ** 2, axis=1)
    assert S.start == int(np.argmin(d))


def test_no_sample_closes(ortho):
    g = actuated_grid(ortho, 3, {"rho1": (1.45, 1.5), "rho2": (1.45, 1.5)})  # |AB| > 2L everywhere
    with pytest.raises(UnreachableError, match="no sample"):
        continuation(ortho, g)


def test_kappa_of_and_gci():
    J = np.array([[[2.0, 0.0], [0.0, 1.0]], [[1.0, 1.0], [1.0, 1.0]], [[np.nan, 0], [0, 1]]])
    k = kappa_of(J)
    assert k[0] == 2.0 and math.isinf(k[1]) and math.isnan(k[2])
    assert gci(k, np.array([1.0, 1.0, 1.0])) == pytest.approx(0.25)  # (1/2 + 0) / 2, nan left out
    assert gci(np.array([1.0, 4.0]), np.array([3.0, 1.0])) == pytest.approx((3 + 0.25) / 4)
    with pytest.raises(PkmError, match="GCI"):
        gci(np.array([1.0]), np.array([0.0]))


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"frame": "nope"}, "unknown frame 'nope'"),
        ({"frame": "tool", "reference": "nope"}, "unknown reference 'nope'"),
        ({"frame": "base_link"}, "frame 'base_link' cannot move relative to 'world'"),
        ({"frame": "tool", "rows": "xw"}, "unknown task row"),
        ({"frame": "tool", "rows": "x,x"}, "repeat"),
        ({"frame": "tool", "rows": 5}, "rows must be"),
        ({"frame": "tool", "grid": 1}, "grid"),
        ({"frame": "tool", "tol": float("nan")}, "tol must be"),
        ({"frame": "tool", "tol": -1}, "tol must be"),
        ({"frame": "tool", "tol": 0.0}, "tol must be"),
        ({"frame": "tool", "tol": "x"}, "tol must be"),
        ({"frame": "tool", "tol": True}, "tol must be"),
        ({"frame": "tool", "length": float("nan")}, "characteristic length"),
        ({"frame": "tool", "length": -1.0}, "characteristic length"),
        ({"frame": "tool", "bounds": {"rho1": "01"}}, "two numbers"),
        ({"frame": "tool", "bounds": {"rho1": ("0", "1")}}, "two numbers"),
        ({"frame": "tool", "bounds": {"rho1": (0, 1, 2)}}, "two numbers"),
    ],
)
def test_analyze_argument_errors(ortho, kw, needle):
    with pytest.raises(PkmError, match=needle):
        analyze(ortho, **kw)


@pytest.mark.parametrize("robot", [5, None, object()])
def test_analyze_refuses_what_is_not_a_robot(robot):
    with pytest.raises(PkmError, match="robot must be a loaded robot"):
        analyze(robot, "tool")


def test_analyze_accepts_a_path_and_reports_rows_xyz(ortho):
    from pkm.describe.assets import asset_path

    a = analyze(asset_path("orthoglide_2dof"), "tool", rows="xyz", grid=8, refine=False)
    # two actuators reach a surface of three coordinates: no volume
    assert a.workspace_area is None and a.workspace_volume is None and a.occupancy is None and a.points.shape[1] == 3
    # a planar machine: z never moves, and J (3 x 2) keeps rank 2 (kappa of its two singular values)
    assert np.allclose(a.points[a.samples.solved, 2], a.points[a.samples.start, 2])
    assert np.all(np.isfinite(a.kappa[a.samples.solved]))


@pytest.mark.parametrize("n", [600, (500, 501), 10**400, 250_001])
def test_grids_over_the_sample_limit_are_refused_before_allocating(ortho, n):
    from pkm.analysis.sampling import MAX_SAMPLES

    with pytest.raises(PkmError, match=f"limit {MAX_SAMPLES}|in \\[2, {MAX_SAMPLES}\\]"):
        actuated_grid(ortho, n)
    assert actuated_grid(ortho, 500).axes[0].size == 500  # 500 x 500 = MAX_SAMPLES: allowed


def test_forward_restarts_keyword_is_checked_and_zero_keeps_a_warm_solution():
    """The continuation solves neighbour-seeded samples with ``restarts=0`` (no random restarts)."""
    robot = pkm.load("orthoglide_2dof")
    q0 = robot.forward([0.5, 0.5])
    q = robot.forward([0.52, 0.5], seed=q0, restarts=0)
    assert np.allclose(q, robot.forward([0.52, 0.5], seed=q0), atol=1e-12)
    for bad in (-1, 1.5, "2"):
        with pytest.raises(PkmError, match="restarts"):
            robot.forward([0.52, 0.5], seed=q0, restarts=bad)
    Q, ok = robot.forward_many([[0.52, 0.5]], seeds=q0, restarts=0)
    assert ok.all() and np.allclose(Q[0], q, atol=1e-12)


def test_analyze_without_a_frame_takes_the_robots_task(ortho):
    """frame=None: robot.task (tool in table, rows xy, for the paper's Orthoglide); a frame
    given alone: in world, rows xy, as before; the same numbers when the tasks coincide."""
    own = analyze(ortho, grid=6, refine=False)
    assert (own.task.frame, own.task.reference, own.task.rows) == ("tool", "table", "xy")
    same = analyze(ortho, "tool", "table", grid=6, refine=False)
    assert own.task == same.task and own.workspace_area == same.workspace_area
    np.testing.assert_array_equal(own.kappa, same.kappa)
    world = analyze(ortho, "tool", grid=6, refine=False)
    assert (world.task.reference, world.task.rows) == ("world", "xy")
    assert analyze(ortho, rows="x", grid=6, refine=False).task.rows == "x"
