"""Analytic FK/IK of the 2-PRR: round trips, assembly/working mode, joint values from angles."""

import math

import numpy as np
import pytest

from pkm import Design, UnreachableError
from pkm.paper.analytic import forward_c, gammas, inverse_rho, joint_values_from_gammas, link_directions
from pkm.paper.frames import slider_axes_world, table_to_world, world_to_table

from .conftest import sample_working_configurations

rng = np.random.default_rng(1)
DESIGNS = [Design.from_degrees(g, t) for g, t in [(45, 45), (60, 45), (30, -20), (70, 130)]]


@pytest.mark.parametrize("design", DESIGNS, ids=lambda d: f"g{d.gamma1_deg:.0f}t{d.theta1_deg:.0f}")
def test_fk_ik_round_trip_and_link_lengths(design):
    for rho in sample_working_configurations(design, 50, rng):
        C = forward_c(design, rho[0], rho[1])
        r1, r2, _ = slider_axes_world(design)
        assert np.linalg.norm(C - rho[0] * r1) == pytest.approx(design.length, abs=1e-12)
        assert np.linalg.norm(C - rho[1] * r2) == pytest.approx(design.length, abs=1e-12)
        np.testing.assert_allclose(inverse_rho(design, C), rho[:2], atol=1e-10)


def test_assembly_mode_sign():
    d = Design()
    C = forward_c(d, 0.8, 0.9)
    g2, g3 = gammas(d, 0.8, 0.9, C)
    assert math.sin(g2 + g3) > 0
    C2 = forward_c(d, 0.8, 0.9, mode=-1)
    g2, g3 = gammas(d, 0.8, 0.9, C2)
    assert math.sin(g2 + g3) < 0


def test_case1_geometry():
    d = Design()
    np.testing.assert_allclose(forward_c(d, 1.0, 1.0), [0.0, 0.0], atol=1e-15)
    r1, r2, r3 = slider_axes_world(d)
    np.testing.assert_allclose(r1, [-1, 0], atol=1e-15)
    np.testing.assert_allclose(r2, [0, -1], atol=1e-15)
    g2, g3 = gammas(d, 1.0, 1.0, np.zeros(2))
    assert math.degrees(g2) == pytest.approx(45) and math.degrees(g3) == pytest.approx(45)


def test_link_directions_are_r4_r5_of_the_paper():
    d = Design.from_degrees(50, 10)
    rho = sample_working_configurations(d, 1, rng)[0]
    C = forward_c(d, rho[0], rho[1])
    r4, r5 = link_directions(d, rho[0], rho[1], C)
    g2, g3 = gammas(d, rho[0], rho[1], C)
    np.testing.assert_allclose(r4, [math.sin(g3), math.cos(g3)], atol=1e-14)
    np.testing.assert_allclose(r5, [-math.sin(g2), math.cos(g2)], atol=1e-14)


def test_joint_values_from_gammas_inverts_gammas():
    for d in DESIGNS:
        for rho in sample_working_configurations(d, 20, rng):
            C = forward_c(d, rho[0], rho[1])
            g2, g3 = gammas(d, rho[0], rho[1], C)
            np.testing.assert_allclose(joint_values_from_gammas(d, g2, g3), rho[:2], atol=1e-12)


def test_table_frame_round_trip_and_axes():
    d = Design.from_degrees(45, 45)
    p = rng.normal(size=(10, 2))
    np.testing.assert_allclose(world_to_table(d, table_to_world(d, p, 0.3), 0.3), p, atol=1e-14)
    # table origin moves along r3 with rho3; T's y axis is r3
    np.testing.assert_allclose(table_to_world(d, np.array([0.0, 1.0]), 0.0), slider_axes_world(d)[2], atol=1e-15)


def test_unreachable():
    with pytest.raises(UnreachableError):
        forward_c(Design(), 1.5, 1.5)
    with pytest.raises(UnreachableError):
        inverse_rho(Design(), np.array([3.0, 3.0]))
    assert np.isnan(forward_c(Design(), 1.5, 1.5, strict=False)).all()
