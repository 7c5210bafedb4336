"""The tool-neutral machine description: tree, masses, variants."""

import pytest

import pkm
from pkm import DesignError
from pkm.describe.description import describe


def test_tree_is_a_tree_and_names_are_unique():
    for closure in ("3d", "6d"):
        d = describe(pkm.Design(), closure=closure)
        links = [lk.name for lk in d.links]
        assert len(links) == len(set(links))
        children = [j.child for j in d.joints]
        assert len(children) == len(set(children)) and set(children) == set(links) - {"base_link"}
        assert all(j.parent in links for j in d.joints)
        assert d.closure[0] in links and d.closure[1] in links
        assert all(lk.mass > 0 and min(lk.inertia) > 0 for lk in d.links)


def test_variants():
    assert describe(pkm.Design(table=False)).actuated == ("rho1", "rho2")
    six = describe(pkm.Design(), closure="6d")
    assert six.closure == ("C_link", "C_BC") and any(j.name == "joint_C" for j in six.joints)
    with pytest.raises(DesignError):
        describe(pkm.Design(), closure="2d")


def test_sizes_scale_with_L():
    a = describe(pkm.Design(length=1.0))
    b = describe(pkm.Design(length=2.0))
    la = next(lk for lk in a.links if lk.name == "link_AC")
    lb = next(lk for lk in b.links if lk.name == "link_AC")
    assert lb.shapes[0].dims[0] == pytest.approx(2 * la.shapes[0].dims[0])
