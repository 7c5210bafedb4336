"""Closure sidecar parsing and validation."""

import pytest

import pkm
from pkm import ClosureSpecError
from pkm.core.sidecar import parse_sidecar
from pkm.describe.assets import asset_path

GOOD = {"closed_loop": [["tool", "C_BC"]], "type": ["3d"], "name_mot": ["rho1", "rho2", "rho3"]}


def test_parse_good_mapping_and_text():
    s = parse_sidecar(GOOD)
    assert s.pairs == (("tool", "C_BC"),) and s.types == ("3d",) and s.design is None
    s2 = parse_sidecar("closed_loop: [[tool, C_BC]]\ntype: ['6D']\nname_mot: [rho1, rho2, rho3]\n")
    assert s2.types == ("6d",)


@pytest.mark.parametrize(
    "doc, match",
    [
        ({**GOOD, "type": ["3d", "3d"]}, "'type' has 2 entries but 'closed_loop' has 1"),
        ({**GOOD, "type": ["4d"]}, r"type\[0\] = '4d'"),
        ({k: v for k, v in GOOD.items() if k != "name_mot"}, "missing key 'name_mot'"),
        ({**GOOD, "closed_loop": [["tool"]]}, r"closed_loop\[0\] must be a pair"),
        ({**GOOD, "closed_loop": [["tool", "tool"]]}, "on itself"),
        ({**GOOD, "name_mot": ["rho1", "rho1"]}, "twice"),
        ({**GOOD, "name_mot": "rho1"}, "must be a list"),
        ({**GOOD, "name_mot": [1, 2]}, r"name_mot\[0\]"),
        ({**GOOD, "design": {"gamma1_deg": 100}}, "design"),
        ([1, 2], "must be a mapping"),
    ],
)
def test_malformed(doc, match):
    with pytest.raises(ClosureSpecError, match=match):
        parse_sidecar(doc)


def test_malformed_yaml_names_the_file(tmp_path):
    p = tmp_path / "x.closures.yaml"
    p.write_text("closed_loop: [[tool, C_BC]\n")
    with pytest.raises(ClosureSpecError, match="x.closures.yaml: malformed YAML"):
        parse_sidecar(p)


@pytest.mark.parametrize(
    "change, match",
    [
        ({"closed_loop": [["tool", "nowhere"]]}, "unknown frame 'nowhere'"),
        ({"name_mot": ["rho1", "rho2", "rho9"]}, "unknown joint 'rho9'"),
        ({"closed_loop": [["tool", "link_AC"]]}, "same body"),
    ],
)
def test_unknown_names_against_model(change, match):
    with pytest.raises(ClosureSpecError, match=match):
        pkm.load(asset_path("assisted_pkm"), closures={**GOOD, **change})


def test_six_d_closure_welds_the_links():
    """A '6d' closure between the two link ends also locks the relative rotation at C
    (the revolute C is no longer free): the mechanism loses one degree of freedom."""
    with pytest.raises(ClosureSpecError, match="3 actuated joint.*2 degree"):
        pkm.load(asset_path("assisted_pkm"), closures={**GOOD, "type": ["6d"]})
    assert pkm.load(asset_path("assisted_pkm"), closures=GOOD).mobility == 3


def test_actuator_count_must_match_mobility():
    with pytest.raises(ClosureSpecError, match="1 actuated joint.*3 degree"):
        pkm.load(asset_path("assisted_pkm"), closures={**GOOD, "name_mot": ["rho1"]})
