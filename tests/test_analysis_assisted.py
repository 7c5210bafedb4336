"""pkm.analysis on the assisted PKM (tool in the table frame) and on singular configurations,
against the paper's closed form (docs/model.md sections 3-6) and the reproduction's singularity loci."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pkm
from pkm.analysis import analyze
from pkm.analysis.singularities import classify
from pkm.paper.analytic import forward_c, gammas, joint_values_from_gammas
from pkm.paper.closed_form import J_o, J_op, kappa
from pkm.paper.design import PRESETS
from pkm.reproduction import singularity as cf_sing

DESIGN = PRESETS["orthoglide"]


@pytest.fixture(scope="module")
def assisted():
    return pkm.load("assisted_pkm")


@pytest.fixture(scope="module")
def result(assisted):
    return analyze(assisted, "tool", "table", "xy", grid=(24, 24, 5))


def _angles(rho, strict=True):
    C = forward_c(DESIGN, rho[..., 0], rho[..., 1], strict=strict)
    return gammas(DESIGN, rho[..., 0], rho[..., 1], C)


def test_best_kappa_op_is_one_at_case_2(result):
    """Case 2 of the paper: gamma1 = theta1 = 45 deg, isotropic at gamma2 = gamma3 = 32.3049 deg,
    rho1 = rho2 = 0.7559 m."""
    b = result.best
    assert abs(b.kappa - 1.0) < 1e-7
    g2, g3 = _angles(b.actuated[:2])
    assert abs(float(kappa(J_op(DESIGN.gamma1, g2, g3))) - 1.0) < 1e-7
    assert math.degrees(g2) == pytest.approx(32.3049, abs=1e-3)
    assert math.degrees(g3) == pytest.approx(32.3049, abs=1e-3)
    r, _ = joint_values_from_gammas(DESIGN, math.radians(32.3049), math.radians(32.3049))
    np.testing.assert_allclose(b.actuated[:2], [r, r], atol=1e-4)
    assert abs(r - 0.7559) < 2e-4  # the paper prints 4 digits


def test_kappa_op_equals_the_closed_form_at_every_sample(result):
    ok = result.samples.solved
    g2, g3 = _angles(result.samples.actuated[ok])
    k_ref = kappa(J_op(DESIGN.gamma1, g2, g3))
    assert np.max(np.abs(result.kappa[ok] - k_ref) / k_ref) <= 1e-9
    assert result.gci_weighting == "actuated_volume"  # J_op is 2 x 3
    assert result.area_jacobian is None and result.workspace_area == result.occupancy.measure


def test_classification_matches_the_closed_form_at_every_sample(result):
    """Generic parallel distance sigma_2/sigma_1 of [L r4_perp, L r5_perp] (two columns of length L at angle
    gamma2 + gamma3) is sqrt((1 - |cos(g2 + g3)|) / (1 + |cos(g2 + g3)|)); kinds agree with
    pkm.reproduction.singularity.classify."""
    ok = result.samples.solved
    g2, g3 = _angles(result.samples.actuated[ok])
    c = np.abs(np.cos(g2 + g3))
    np.testing.assert_allclose(result.classes.parallel_distance[ok], np.sqrt((1 - c) / (1 + c)), rtol=1e-9, atol=1e-12)
    kinds = np.array([cf_sing.classify(DESIGN, a, b).kind for a, b in zip(g2, g3, strict=True)])
    # the paper's 'serial' (B_op losing rank) leaves J_op of rank 2: not a task singularity of the assisted PKM
    expected = np.where(kinds == "parallel", 2, 0)
    np.testing.assert_array_equal(result.classes.kind[ok], expected)


def _q_from_rho(robot, rho):
    return robot.forward(rho)  # default seed = the working mode


def test_exact_serial_singularity_of_the_orthoglide_is_serial_and_not_for_the_assisted_pkm(assisted):
    """Leg AC perpendicular to its slider, cos(gamma1 - gamma3) = 0 (docs/model.md section 4): J_o loses rank,
    J_op keeps it (the table column supplies the lost direction)."""
    ortho = pkm.load("orthoglide_2dof", rho_limits=((-1.5, 1.5), (-1.5, 1.5), (-1.0, 1.0)))
    g3 = DESIGN.gamma1 - math.pi / 2  # cos(g1 - g3) = 0
    g2 = math.radians(60.0)
    r1, r2 = joint_values_from_gammas(DESIGN, g2, g3)
    d = cf_sing.distances(DESIGN.gamma1, g2, g3)
    assert float(d["serial_AC"]) < 1e-12 and float(d["parallel"]) > 0.1
    q = ortho.forward([r1, r2])
    c = classify(ortho, q, "tool", "world", "xy")
    assert c["kind"] == "serial" and c["serial_distance"] < 1e-8
    assert float(kappa(J_o(DESIGN.gamma1, g2, g3))) > 1e8  # closed form: kappa_o infinite there
    big = pkm.load("assisted_pkm", rho_limits=((-1.5, 1.5), (-1.5, 1.5), (-1.0, 1.0)))
    qa = big.forward([r1, r2, 0.0])
    c = classify(big, qa, "tool", "table", "xy")
    assert c["kind"] == "none"
    assert c["serial_distance"] == pytest.approx(1.0 / float(kappa(J_op(DESIGN.gamma1, g2, g3))), rel=1e-9)


def test_near_parallel_singularity_is_classified_parallel(assisted):
    """Links AC and BC almost aligned (|AB| = 2L - 1e-10 m): generic distance ~ sqrt of the closed form's."""
    r1 = 1.4
    r2 = math.sqrt(4.0 - r1 * r1) - 1e-10
    q = assisted.forward([r1, r2, 0.0])
    g2, g3 = _angles(np.array([r1, r2]))
    sp = abs(math.sin(g2 + g3))
    assert sp < 1e-4
    c = classify(assisted, q, "tool", "table", "xy", tol=1e-4)
    cf = cf_sing.classify(DESIGN, g2, g3, tol=1e-4)
    assert c["kind"] == cf.kind == "parallel"
    cc = abs(math.cos(g2 + g3))
    assert c["parallel_distance"] == pytest.approx(math.sqrt((1 - cc) / (1 + cc)), rel=1e-5)


def test_serial_loci_match_the_closed_form_loci():
    """Orthoglide with the sliders allowed past O: the legs cross their serial singularities inside the grid;
    every serial locus point (sign change of det J_o between neighbours) is on an edge of the grid that a
    closed-form locus cos(gamma1 - gamma3) = 0 or cos(gamma1 - gamma2) = 0 crosses, and the generic path
    finds as many crossings as the closed form on the same grid."""
    ortho = pkm.load("orthoglide_2dof", rho_limits=((-0.9, 1.5), (-0.9, 1.5), (-1.0, 1.0)))
    a = analyze(ortho, "tool", "world", "xy", grid=50, refine=False)
    L = a.loci["serial"]
    assert L.shape[0] > 20
    g = a.grid
    for p in L:
        # the two samples the locus point lies between (it is off the cell centres along one axis)
        u = (p - g.lower) / g.steps - 0.5
        ax = int(np.argmax(np.abs(u - np.round(u))))
        e = np.zeros(2)
        e[ax] = g.steps[ax] / 2
        (a2, a3), (b2, b3) = _angles(p - e), _angles(p + e)
        serial = lambda x2, x3: math.cos(DESIGN.gamma1 - x3) * math.cos(DESIGN.gamma1 - x2)  # noqa: E731
        assert serial(a2, a3) * serial(b2, b3) < 0  # a closed-form serial locus crosses this edge
        assert math.sin(a2 + a3) * math.sin(b2 + b3) > 0  # and no parallel one
    # the closed form's sign changes of det J_o on the same grid are found by the generic path
    ok = a.samples.solved.reshape(a.grid.shape)
    G2, G3 = _angles(a.samples.actuated, strict=False)
    Jref = J_o(DESIGN.gamma1, np.where(np.isfinite(G2), G2, 0.5), np.where(np.isfinite(G3), G3, 0.5), strict=False)
    det = np.linalg.det(Jref).reshape(a.grid.shape)
    n_ref = int(
        np.sum(ok[1:] & ok[:-1] & (np.sign(det[1:]) != np.sign(det[:-1])))
        + np.sum(ok[:, 1:] & ok[:, :-1] & (np.sign(det[:, 1:]) != np.sign(det[:, :-1])))
    )
    # (parallel loci between two solved samples; the folds where the continuation stopped pair a solved
    # sample with a boundary one)
    pp, _ = a.locus_pairs["parallel"]
    between_solved = int(np.sum(a.samples.solved[pp[:, 0]] & a.samples.solved[pp[:, 1]] & (pp[:, 0] != pp[:, 1])))
    assert L.shape[0] + between_solved == n_ref


def test_area_of_W_op_at_grid_30_is_within_2_percent_of_the_reproduction(assisted):
    """The reproduction's W_op (task-space grid of the table-frame points, pkm.reproduction.workspace) is
    6.2348 m^2 (docs/model.md section 7); 3 actuators for 2 rows: the measure is the occupancy of the
    reached points, not a Jacobian integral."""
    from pkm.reproduction.workspace import workspace

    ref = workspace(DESIGN, 0.01).W_op.area
    assert abs(ref - 6.2348) < 0.02
    a = analyze(assisted, "tool", "table", grid=30, refine=False)
    assert a.area_error is not None and a.area_error < 0.02 * ref
    assert abs(a.workspace_area - ref) <= min(a.area_error, 0.02 * ref)
