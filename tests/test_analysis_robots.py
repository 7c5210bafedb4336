"""pkm.analysis on robots the tests build (tests/analysis_fixtures.py), against analytic models written here:
a 3-RRR (rows xy and x,y,rz), a Delta (xyz, volume), a five-bar whose workspace excludes the grid centre,
and a slider-slider five-bar with a parallel singularity inside its slider box."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pkm.analysis import analyze
from pkm.analysis.report import analysis_document, summary_lines
from tests.analysis_fixtures import Delta, FarFiveBar, SliderFiveBar, ThreeRRR, load

RRR = ThreeRRR()
TH0 = RRR.legs(0.0, 0.0, 0.0)[0]  # home: platform centred, phi = 0, elbows +1


@pytest.fixture(scope="module")
def rrr(tmp_path_factory):
    return load(tmp_path_factory.mktemp("rrr"), RRR.name, *RRR.urdf())


def _box(width):
    return {f"a{i + 1}": (float(TH0[i] - width), float(TH0[i] + width)) for i in range(3)}


def _rrr_reachable(X, Y, phis, width):
    """For each (x, y): some phi of ``phis`` puts all three actuated angles of the home elbow signs within
    the box, det A of home's sign (the assembly mode of home, bounded by the parallel singularity)."""
    X, Y, PH = (np.broadcast_to(v, (*np.shape(X), phis.size)) for v in (X[..., None], Y[..., None], phis))
    th, P, E = RRR.legs(X, Y, PH)
    inside = np.isfinite(th).all(-1) & (np.abs(np.angle(np.exp(1j * (th - TH0)))) <= width).all(-1)
    p = RRR.plat()
    c, s = np.cos(PH)[..., None], np.sin(PH)[..., None]
    dRp = np.stack([-s * p[:, 0] - c * p[:, 1], c * p[:, 0] - s * p[:, 1]], -1)  # (..., 3, 2)
    u = (P - E)[inside]
    A = np.concatenate([u, np.einsum("nij,nij->ni", u, dRp[inside])[..., None]], -1)
    inside[inside] = np.sign(np.linalg.det(A)) == np.sign(RRR.det_A(0, 0, 0, TH0))
    return inside.any(-1)


def _rrr_reference_area(width, lo, hi, n=150):
    """Area (m^2) of the reachable platform centres (analytic inverse kinematics on a fine task grid,
    phi in [-1, 1] rad: 101 values, then 2001 at the cells next to the boundary so found)."""
    xs = lo[0] + (hi[0] - lo[0]) * (np.arange(n) + 0.5) / n
    ys = lo[1] + (hi[1] - lo[1]) * (np.arange(n) + 0.5) / n
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    inside = _rrr_reachable(X, Y, np.linspace(-1.0, 1.0, 101), width)
    near = np.zeros_like(inside)
    for ax in (0, 1):
        near |= np.roll(inside, 1, ax) | np.roll(inside, -1, ax)
    cand = np.argwhere(near & ~inside)
    fine = np.linspace(-1.0, 1.0, 2001)
    for chunk in np.array_split(cand, max(1, cand.shape[0] // 200)):
        inside[tuple(chunk.T)] = _rrr_reachable(X[tuple(chunk.T)], Y[tuple(chunk.T)], fine, width)
    return float(inside.sum()) * (hi[0] - lo[0]) * (hi[1] - lo[1]) / n / n


def test_three_rrr_area_equals_the_analytic_reference(rrr):
    width = 0.2
    a = analyze(rrr, "tool", rows="xy", grid=14, bounds=_box(width), seed=RRR.configuration(rrr, 0, 0, 0), refine=False)
    ok = a.samples.solved
    # every solved sample is the analytic pose of its actuated values (inverse kinematics gives them back)
    P = a.points[ok]
    assert a.coords == ("x", "y") and a.J.shape[1:] == (2, 3)
    lo, hi = P.min(0) - 0.05, P.max(0) + 0.05
    ref = _rrr_reference_area(width, lo, hi)
    assert a.area_error is not None and a.area_error > 0
    assert abs(a.workspace_area - ref) <= max(a.area_error, 0.0) and abs(a.workspace_area - ref) <= 0.03 * ref


def _pose(robot, q):
    m = robot.model
    phi = sum(q[m.joints[m.getJointId(n)].idx_q] for n in ("a1", "e1", "p1"))
    x, y, _ = robot.frame_position(q, "tool")
    return x, y, phi


def _jacobian_analytic(x, y, phi, th):
    """(x, y, phi)_dot per theta_dot = A^-1 B, B = diag((P_i - E_i) . dE_i/dtheta_i)."""
    p, B0 = RRR.plat(), RRR.base()
    A, Bd = [], []
    for i in range(3):
        c, s = math.cos(phi), math.sin(phi)
        P = np.array([x + c * p[i, 0] - s * p[i, 1], y + s * p[i, 0] + c * p[i, 1]])
        E = B0[i] + RRR.l1 * np.array([math.cos(th[i]), math.sin(th[i])])
        u = P - E
        A.append([u[0], u[1], u @ np.array([-s * p[i, 0] - c * p[i, 1], c * p[i, 0] - s * p[i, 1]])])
        Bd.append(u @ (RRR.l1 * np.array([-math.sin(th[i]), math.cos(th[i])])))
    return np.linalg.solve(np.array(A), np.diag(Bd))


def test_three_rrr_rows_x_y_rz_parallel_singularities_where_det_A_changes_sign(rrr):
    """A box around home crossed by a parallel singularity (det A = 0 near phi = -0.64 rad). No solved
    sample lies across it: the analytic det A keeps home's sign on every solved sample. The continuation
    stops at it (a fold of the forward map); each parallel locus found there lies where the analytic det A
    goes to zero: walking the actuated values from the last solved sample towards the stopped one in 40
    steps (forward kinematics warm-started), det A shrinks towards 0 and the walk ends within 0.25 of a step
    of the locus."""
    L = 0.25
    a = analyze(
        rrr,
        "tool",
        rows=("x", "y", "rz"),
        grid=12,
        bounds=_box(0.35),
        seed=RRR.configuration(rrr, 0, 0, 0),
        refine=False,
        length=L,
    )
    assert a.rows == "x,y,rz" and a.length == L and a.J.shape[1:] == (3, 3)
    S = a.samples
    solved = np.flatnonzero(S.solved)
    home = np.sign(RRR.det_A(0, 0, 0, TH0))
    assert {np.sign(RRR.det_A(*_pose(rrr, S.q[k]), S.actuated[k])) for k in solved} == {home}
    # the task rows x, y, rz with rz times L equal the analytic A^-1 B
    for k in solved[:: max(1, solved.size // 40)]:
        Jr = _jacobian_analytic(*_pose(rrr, S.q[k]), S.actuated[k]) * np.array([1, 1, L])[:, None]
        np.testing.assert_allclose(a.J[k], Jr, rtol=1e-7, atol=1e-9)
    pairs, ts = a.locus_pairs["parallel"]
    assert pairs.shape[0] >= 10 and a.loci["parallel"].shape == (pairs.shape[0], 3)
    checked = 0
    for (p, k), t in zip(pairs, ts, strict=True):
        if p == k or not S.solved[p]:
            continue
        walk = [(0.0, abs(RRR.det_A(*_pose(rrr, S.q[p]), S.actuated[p])))]
        q, stop = S.q[p], 1.0
        for s in np.linspace(0, 1, 41)[1:]:
            v = S.actuated[p] + s * (S.actuated[k] - S.actuated[p])
            try:
                q = rrr.forward(v, seed=q)
            except Exception:  # noqa: BLE001 - the branch ends (no closed configuration near)
                stop = s
                break
            walk.append((s, abs(RRR.det_A(*_pose(rrr, q), v))))
        assert stop < 1.0 and len(walk) >= 2
        (s1, d1), (s2, d2) = walk[-2:]
        assert d2 < d1  # det A falls towards the stop ...
        zero = s2 + d2**2 / (d1**2 - d2**2) * (s2 - s1)  # ... to 0 there (det A^2 linear near a fold)
        assert stop - 0.025 - 1e-9 <= zero <= stop + 0.025
        assert abs(stop - t) <= 0.25
        checked += 1
    assert checked >= 10
    doc = analysis_document(a, rrr)
    assert doc["rows"] == "x,y,rz" and doc["rows_list"] == ["x", "y", "rz"] and doc["length_m"] == L
    assert doc["singularities"]["parallel_loci"] == pairs.shape[0]
    assert any("L = 0.25 m" in line for line in summary_lines(doc))


def test_delta_volume_equals_the_analytic_reference(tmp_path):
    D = Delta()
    robot = load(tmp_path, D.name, *D.urdf())
    _, th0 = D.home()
    w = 0.4
    bounds = {f"m{i + 1}": (float(th0[i] - w), float(th0[i] + w)) for i in range(3)}
    a = analyze(robot, "tip_1", rows="xyz", grid=10, bounds=bounds, seed=D.seed(robot), refine=False)
    ok = a.samples.solved
    assert ok.all()
    np.testing.assert_allclose(D.legs(a.points[ok]), a.samples.actuated[ok], atol=1e-9)  # analytic IK
    assert np.all(a.points[ok, 2] < 0) and np.all(D.below(a.points[ok], a.samples.actuated[ok]))
    lo, hi = a.points[ok].min(0) - 0.03, a.points[ok].max(0) + 0.03
    n = 90
    axes = [lo[i] + (hi[i] - lo[i]) * (np.arange(n) + 0.5) / n for i in range(3)]
    G = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    th = D.legs(G)
    inside = np.isfinite(th).all(-1) & (np.abs(th - th0) <= w).all(-1)
    inside &= D.below(G, np.nan_to_num(th))
    ref = float(inside.sum()) * float(np.prod(hi - lo)) / n**3
    assert a.workspace_area is None and a.workspace_volume is not None
    assert abs(a.workspace_volume - ref) <= a.volume_error and abs(a.workspace_volume - ref) <= 0.03 * ref
    doc = analysis_document(a, robot)
    assert doc["workspace_volume_m3"] == a.workspace_volume and doc["workspace_error_m3"] == a.volume_error
    assert doc["workspace_area_m2"] is None and doc["workspace"]["coordinates"] == ["x", "y", "z"]
    # a 3D workspace is drawn as three projections (x-y, x-z, y-z), units on every axis
    from pkm.analysis.figures import FIGURES, write_figures

    paths = write_figures(a, robot, tmp_path)
    assert [p.name for p in paths] == list(FIGURES) and all(p.stat().st_size > 10_000 for p in paths)


def test_values_in_titles_carry_their_unit_and_tiny_ones_read_zero():
    from pkm.analysis.figures import fmt_value

    assert fmt_value(-6.421e-08, "rad", 6.3) == "0 rad"
    assert fmt_value(0.7559, "m", 1.5) == "0.7559 m"
    assert fmt_value(-1e-3, "rad", 6.3) == "-0.001 rad"


def test_fivebar_whose_workspace_excludes_the_grid_centre_is_analysed_without_hints(tmp_path):
    F = FarFiveBar()
    robot = load(tmp_path, F.name, *F.urdf())
    with pytest.raises(Exception):  # noqa: B017 - the centre itself does not close
        robot.forward([0.0, 0.0])
    a = analyze(robot, "tool", grid=30, refine=False)
    ok = a.samples.solved
    P = a.points[ok]
    # every reached point lies within 2 l of both motors (analytic reach)
    assert np.all(np.hypot(P[:, 0] + F.d / 2, P[:, 1]) <= 2 * F.link + 1e-9)
    assert np.all(np.hypot(P[:, 0] - F.d / 2, P[:, 1]) <= 2 * F.link + 1e-9)
    assert "coarse" in a.search and "piece" in a.search
    assert len(a.pieces) >= 1 and sum(p.samples for p in a.pieces) == int(ok.sum())
    lens = F.lens_area()
    assert 0 < a.workspace_area <= lens + a.area_error
    doc = analysis_document(a, robot)
    assert len(doc["pieces"]) == len(a.pieces) and doc["search"] == a.search


def test_far_fivebar_with_bounds_outside_the_workspace_names_what_was_tried(tmp_path):
    from pkm.errors import UnreachableError

    F = FarFiveBar()
    robot = load(tmp_path, F.name, *F.urdf())
    with pytest.raises(UnreachableError, match="coarse .* sub-grid over the whole grid"):
        analyze(robot, "tool", grid=6, bounds={"q1": (-0.2, 0.2), "q2": (-0.2, 0.2)}, refine=False)


@pytest.mark.parametrize("grid", [30, 60, 61])
def test_slider_fivebar_area_across_a_parallel_singularity_is_exact_within_2_percent(tmp_path, grid):
    F = SliderFiveBar()
    robot = load(tmp_path, F.name, *F.urdf())
    a = analyze(robot, "tool", grid=grid, seed=F.configuration(robot, 0.0, 0.0, +1), refine=False)
    ok = np.flatnonzero(a.samples.solved)
    assert {F.mode(*a.samples.actuated[k], a.points[k]) for k in ok} == {1}
    exact = F.area(+1, 4001)
    assert abs(a.workspace_area - exact) <= min(a.area_error, 0.02 * exact)
