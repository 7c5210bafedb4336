"""Robots are picklable (sent to Dask workers): rebuilt from their source, equal (issue 21, item 6)."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import pkm
from pkm.errors import PkmError

from . import closed_fixtures as F

CASES = [
    ("assisted_pkm", {}, {}),
    ("assisted_pkm", {"gamma1_deg": 50}, {}),
    ("fivebar", {}, {"frame": "tool", "reference": "world"}),
    ("orthoglide_2dof", {}, {"frame": "tool", "reference": "world"}),
]


@pytest.mark.parametrize("name, design, frames", CASES)
@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_round_trip_gives_the_same_forward_and_jacobian(name, design, frames, how):
    r = pkm.load(name, **design)
    r2 = pickle.loads(pickle.dumps(r)) if how == "pickle" else copy.deepcopy(r)
    assert type(r2) is type(r) and r2 is not r and r2.model is not r.model
    assert r2.actuated == r.actuated and r2.mobility == r.mobility and r2.urdf_xml == r.urdf_xml
    assert getattr(r2, "design", None) == getattr(r, "design", None)
    rng = np.random.default_rng(7)
    for _ in range(5):
        a = r.lower + rng.uniform(0.3, 0.7, len(r.actuated)) * (r.upper - r.lower)
        q = r.forward(a)
        np.testing.assert_array_equal(r2.forward(a), q)
        np.testing.assert_array_equal(r2.jacobian(q, **frames), r.jacobian(q, **frames))


def test_a_robot_of_a_users_files_round_trips(tmp_path):
    path = F.write(tmp_path, "rssr", *F.rssr())
    with pytest.warns(pkm.PkmWarning, match="idle"):
        r = pkm.load(path)
    r2 = pickle.loads(pickle.dumps(r))
    assert r2.source == r.source and r2.actuated == r.actuated and r2.spec == r.spec


def test_an_mjcf_robot_refuses_saying_how_to_rebuild(tmp_path):
    from pkm.describe.mjcf_gen import mjcf_text

    p = tmp_path / "m.xml"
    p.write_text(mjcf_text(pkm.Design()))
    r = pkm.load(p)
    with pytest.raises(PkmError, match="pkm.load"):
        pickle.dumps(r)


def test_the_sidecars_home_and_effector_survive_a_round_trip(tmp_path):
    import shutil

    from pkm.describe.assets import asset_path

    src = asset_path("fivebar")
    shutil.copy(src, tmp_path / "f.urdf")
    side = src.with_name("fivebar.closures.yaml").read_text() + "home: [0.2, 0.3]\neffector: tip_2\n"
    (tmp_path / "f.closures.yaml").write_text(side)
    r = pkm.load(tmp_path / "f.urdf")
    for r2 in (pickle.loads(pickle.dumps(r)), copy.deepcopy(r)):
        assert r2.task == r.task and r2.task.frame == "tip_2"
        np.testing.assert_array_equal(r2.home, r.home)
        np.testing.assert_array_equal(r2.actuated_values(r2.home), [0.2, 0.3])
