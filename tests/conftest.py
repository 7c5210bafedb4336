"""Shared fixtures and samplers for the test suite."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pkm
from pkm.paper.analytic import forward_c, gammas


@pytest.fixture(scope="session")
def assisted():
    return pkm.load("assisted_pkm")


@pytest.fixture(scope="session")
def orthoglide():
    return pkm.load("orthoglide_2dof")


def sample_working_configurations(design, n, rng, margin=0.05):
    """n slider triples (m) of ``design`` in its working mode, away from singularities.

    Drawn uniformly within the joint limits and kept when the circles meet,
    sin(gamma2 + gamma3) > margin, cos(gamma1 - gamma_i) > margin (the working
    mode of docs/model.md section 2).
    """
    (a1, b1), (a2, b2), (a3, b3) = design.rho_limits
    out = []
    while len(out) < n:
        rho = np.array([rng.uniform(a1, b1), rng.uniform(a2, b2), rng.uniform(a3, b3)])
        C = forward_c(design, rho[0], rho[1], strict=False)
        if not np.all(np.isfinite(C)):
            continue
        g2, g3 = gammas(design, rho[0], rho[1], C)
        g1 = design.gamma1
        if math.sin(g2 + g3) > margin and math.cos(g1 - g3) > margin and math.cos(g1 - g2) > margin:
            out.append(rho)
    return out
