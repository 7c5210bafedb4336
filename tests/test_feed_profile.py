"""Feed profile along an actuator path: closed-form profiles of simple paths, derived here by hand."""

import numpy as np
import pytest

from pkm.planning.feed_profile import feed_profile, node_times, s_at

A = 0.5  # m/s^2
FEED = 0.1  # m/s


def _line(slope: float, L: float = 0.2, n: int = 401):
    s = np.linspace(0.0, L, n)
    rho = np.zeros((n, 3))
    rho[:, 0] = slope * s
    return s, rho


@pytest.mark.parametrize("slope", [1.0, -2.0, 0.25])
def test_straight_path_is_a_trapezoid(slope):
    # rho1 = slope * s: rho1'' = slope * s_ddot, so |s_ddot| <= A / |slope|; from rest to rest
    # x = s_dot^2 = min(FEED^2, 2 (A/|slope|) s, 2 (A/|slope|) (L - s)) (and the rate limit)
    s, rho = _line(slope)
    vmax = np.array([10.0, 10.0, 10.0])
    x = feed_profile(s, rho, np.full(s.size, FEED), np.zeros(s.size, bool), vmax, np.full(3, A), 0.05)
    acc = A / abs(slope)
    expect = np.minimum.reduce([np.full(s.size, min(FEED, 10.0 / abs(slope)) ** 2), 2 * acc * s, 2 * acc * (s[-1] - s)])
    assert x == pytest.approx(expect, rel=1e-12, abs=1e-15)


def test_rate_limit_caps_the_speed():
    s, rho = _line(2.0)
    x = feed_profile(s, rho, np.full(s.size, 1.0), np.zeros(s.size, bool), [0.05, 1, 1], [100.0] * 3, 0.05)
    assert np.sqrt(x.max()) == pytest.approx(0.05 / 2.0, rel=1e-12)  # |rho1'| s_dot <= 0.05


@pytest.mark.parametrize("dt", [0.05, 0.01])
def test_decelerates_into_a_turn_back(dt):
    # rho1 goes up with slope 1 then back down with slope -1 (the path turns back at s_c):
    # the mean slope at the turn is 0, yet the deceleration into it stays within A (slope 1 on the
    # way in): x <= x_c + 2 A |s - s_c|, with the corner speed sqrt(x_c) <= A dt / (2 |jump| = 4)
    L, n = 0.2, 401
    s = np.linspace(0.0, L, n)
    k = n // 2
    rho = np.zeros((n, 3))
    rho[:, 0] = np.where(s <= s[k], s, 2 * s[k] - s)
    corner = np.zeros(n, bool)
    corner[k] = True
    x = feed_profile(s, rho, np.full(n, FEED), corner, [10.0] * 3, [A] * 3, dt)
    xc = x[k]
    assert np.sqrt(xc) <= A * dt / 4 * (1 + 1e-12)
    assert np.all(x <= xc + 2 * A * np.abs(s - s[k]) * (1 + 1e-12) + 1e-15)
    assert x.max() == pytest.approx(FEED**2)  # full feed away from the turn and the ends


def test_times_and_positions_of_a_trapezoid():
    s, rho = _line(1.0)
    x = feed_profile(s, rho, np.full(s.size, FEED), np.zeros(s.size, bool), [10.0] * 3, [A] * 3, 0.05)
    tn = node_times(s, x)
    # by hand: accelerate to FEED over FEED^2/(2A), cruise, decelerate: T = L/FEED + FEED/A
    assert tn[-1] == pytest.approx(s[-1] / FEED + FEED / A, rel=1e-9)
    t = np.array([0.0, 0.1, FEED / A, tn[-1] / 2, tn[-1]])
    pos = s_at(t, s, x, tn)
    ramp = FEED**2 / (2 * A)
    assert pos == pytest.approx([0.0, 0.5 * A * 0.1**2, ramp, s[-1] / 2, s[-1]], rel=1e-9, abs=1e-12)
