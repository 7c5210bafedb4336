"""Closed-loop forward kinematics: closure, agreement with the analytic solution, modes, errors."""

import math

import numpy as np
import pytest

import pkm
from pkm import JointLimitError, PkmError, UnreachableError
from pkm.paper.analytic import forward_c

from .conftest import sample_working_configurations

rng = np.random.default_rng(2)


def test_closes_and_matches_analytic(assisted):
    d = assisted.design
    for rho in sample_working_configurations(d, 100, rng):
        q = assisted.forward(rho)
        assert np.linalg.norm(assisted.constraint_residual(q)) <= 1e-10
        C = assisted.frame_position(q, "tool", "world")
        np.testing.assert_allclose(C[:2], forward_c(d, rho[0], rho[1]), atol=1e-10)
        np.testing.assert_allclose(q[assisted.actuated_idx_q], rho, atol=0)


def test_newton_from_a_perturbed_seed_converges_to_the_same_mode(assisted):
    for rho in sample_working_configurations(assisted.design, 30, rng):
        q0 = assisted.forward(rho)
        seed = q0 + np.where(np.isin(np.arange(5), assisted.passive_idx_v), rng.normal(0, 0.15, 5), 0.0)
        q = assisted.forward(rho, seed=seed)
        np.testing.assert_allclose(q, q0, atol=1e-9)
        assert np.linalg.norm(assisted.constraint_residual(q)) <= 1e-10


def test_other_assembly_mode_through_the_seed(assisted):
    rho = [0.9, 0.8, 0.0]
    d = assisted.design
    Cm = forward_c(d, rho[0], rho[1], mode=-1)
    # seed: passive angles of the other intersection
    from pkm.paper.seed import _signed_angle
    from pkm.paper.frames import slider_axes_world

    r1, r2, _ = slider_axes_world(d)
    seed = assisted.forward(rho).copy()
    seed[1] = _signed_angle(-r1, Cm - rho[0] * r1)
    seed[3] = _signed_angle(-r2, Cm - rho[1] * r2)
    q = assisted.forward(rho, seed=seed + 0.05)
    np.testing.assert_allclose(assisted.frame_position(q)[:2], Cm, atol=1e-10)


def test_generic_newton_without_analytic_seed():
    """A robot loaded without the design extension: neutral seed, pure Newton."""
    from pkm.describe.assets import asset_path

    spec = {"closed_loop": [["tool", "C_BC"]], "type": ["3d"], "name_mot": ["rho1", "rho2", "rho3"]}
    r = pkm.load(asset_path("assisted_pkm"), closures=spec)
    assert r.design is None
    for rho in ([1.0, 1.0, 0.0], [0.7, 0.8, 0.5], [1.2, 0.6, -0.3]):
        q = r.forward(rho)
        assert np.linalg.norm(r.constraint_residual(q)) <= 1e-10
        np.testing.assert_allclose(r.frame_position(q)[:2], forward_c(pkm.Design(), rho[0], rho[1]), atol=1e-10)


def test_unreachable(assisted):
    with pytest.raises(UnreachableError):
        assisted.forward([1.5, 1.5, 0.0])
    spec = {"closed_loop": [["tool", "C_BC"]], "type": ["3d"], "name_mot": ["rho1", "rho2", "rho3"]}
    from pkm.describe.assets import asset_path

    r = pkm.load(asset_path("assisted_pkm"), closures=spec)
    with pytest.raises(UnreachableError, match="cannot close"):
        r.forward([1.5, 1.5, 0.0])


def test_joint_limits_named(assisted):
    with pytest.raises(JointLimitError, match=r"joint 'rho3': value 1.2 is outside its limits \[-1, 1\]") as e:
        assisted.forward([0.5, 0.5, 1.2])
    assert (e.value.joint, e.value.lower, e.value.upper) == ("rho3", -1.0, 1.0)
    with pytest.raises(JointLimitError, match="rho1"):
        assisted.forward([-0.1, 0.5, 0.0])


@pytest.mark.parametrize("bad", [[0.5, 0.5], [0.5, 0.5, 0.0, 0.1], [math.nan, 0.5, 0], [0.5, math.inf, 0], "abc", None])
def test_bad_actuated_values(assisted, bad):
    with pytest.raises(PkmError):
        assisted.forward(bad)


def test_bad_seed(assisted):
    with pytest.raises(PkmError, match="nq = 5"):
        assisted.forward([0.5, 0.5, 0.0], seed=[0.0] * 4)
    with pytest.raises(PkmError, match="non-finite"):
        assisted.forward([0.5, 0.5, 0.0], seed=[0.0, math.nan, 0, 0, 0])


def test_inputs_not_mutated(assisted):
    rho = np.array([0.8, 0.9, 0.1])
    seed = assisted.forward(rho) + 0.01
    seed_copy, rho_copy = seed.copy(), rho.copy()
    assisted.forward(rho, seed=seed)
    np.testing.assert_array_equal(seed, seed_copy)
    np.testing.assert_array_equal(rho, rho_copy)


def test_pose_angles_read_off_a_configuration(assisted):
    from pkm.paper.analytic import gammas as gam

    for rho in sample_working_configurations(assisted.design, 10, rng):
        q = assisted.forward(rho)
        C = forward_c(assisted.design, rho[0], rho[1])
        np.testing.assert_allclose(assisted.pose_angles(q), gam(assisted.design, rho[0], rho[1], C), atol=1e-12)
    from pkm.paper.robot import pose_angles

    with pytest.raises(PkmError):
        pose_angles(pkm.load("fivebar"), [0.0] * 4)
