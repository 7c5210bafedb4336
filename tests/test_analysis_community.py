"""pkm.analysis on a community robot of the closure format (../shared/robots/5bar_linkage: a '6d' closure
on a planar loop with one idle motion, revolute limits without lower/upper)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import pkm
from pkm.errors import ClosureSpecError, PkmError

ROBOTS = Path(__file__).resolve().parents[1].parent / "shared" / "robots"
FIVEBAR = ROBOTS / "5bar_linkage" / "robot.urdf"

pytestmark = pytest.mark.skipif(not FIVEBAR.is_file(), reason=f"community robots not found at {ROBOTS}")


@pytest.fixture(scope="module")
def robot():
    try:
        with warnings.catch_warnings(record=True) as caught:  # the core warns about the idle motion, naming it
            warnings.simplefilter("always")
            r = pkm.load(FIVEBAR, closures=FIVEBAR.parent / "robot.yaml", package_dirs=[str(FIVEBAR.parent)])
    except ClosureSpecError as exc:
        if "degree" in str(exc):  # mobility 3 with 2 motors: refused by a core without idle motions
            pytest.xfail(f"needs the generic core with idle motions (issue 11): {str(exc)[:120]}")
        raise
    assert all("idle" in str(w.message) for w in caught), [str(w.message)[:100] for w in caught]
    return r


def test_infinite_limits_need_bounds_naming_the_joint(robot):
    from pkm.analysis import analyze

    assert not np.isfinite(robot.lower).all()
    with pytest.raises(PkmError, match="mot1"):
        analyze(robot, "effector", rows="xyz", grid=5)


def test_workspace_and_finite_gci_despite_the_idle_motion(robot):
    from pkm.analysis import analyze

    a = analyze(robot, "effector", "world", "xyz", grid=15, bounds={n: (-0.5, 0.5) for n in robot.actuated})
    c = a.samples.counts()
    assert c["solved"] > 0.5 * 15 * 15
    ok = a.samples.solved
    assert np.all(np.isfinite(a.points[ok]))
    assert math.isfinite(a.gci) and 0 < a.gci <= 1
    assert math.isfinite(a.best.kappa) and a.best.kappa >= 1
    # the idle direction of J_c,p is not a singularity: the generic rank is below the passive joint count
    assert a.classes.passive_rank < len(robot.passive_idx_v)
    assert a.classes.counts()["parallel"] < c["solved"]
    # every closed sample moves the effector: its positions span a surface, not a point
    assert np.ptp(a.points[ok], axis=0).max() > 1e-2
