"""Design validation."""

import math

import pytest

from pkm import PRESETS, Design, DesignError, PkmError


@pytest.mark.parametrize("g1", [0.0, 90.0, -5.0, 120.0, float("nan"), float("inf")])
def test_gamma1_outside_open_interval(g1):
    with pytest.raises(DesignError, match="gamma1"):
        Design.from_degrees(g1, 45)


@pytest.mark.parametrize("L", [0.0, -1.0, float("nan")])
def test_length(L):
    with pytest.raises(DesignError):
        Design(length=L)


def test_limits():
    with pytest.raises(DesignError, match="rho2: lower limit 1.0 m is above upper limit 0.5 m"):
        Design(rho_limits=((0, 1), (1.0, 0.5), (-1, 1)))
    with pytest.raises(DesignError):
        Design(rho_limits=((0, 1), (0, 1)))
    with pytest.raises(DesignError):
        Design(rho_limits=((0, "a"), (0, 1), (0, 1)))


def test_is_pkm_error_and_value_error():
    assert issubclass(DesignError, PkmError) and issubclass(PkmError, ValueError)


def test_round_trip_dict_and_presets():
    d = Design.from_degrees(60, 30, 1.2, ((0, 1), (0, 2), (-0.5, 0.5)))
    assert Design.from_dict(d.as_dict()) == d
    assert PRESETS["orthoglide"].gamma1 == pytest.approx(math.pi / 4)
    assert PRESETS["symmetric"].gamma1_deg == pytest.approx(60)
    with pytest.raises(DesignError):
        Design.from_dict({"gamma1_deg": 45})
