"""The workspace measure's error covers the actuated grid's own discretisation (pkm.analysis.workspace).

A 2R arm with q1 a full turn sweeps an annulus (exact area written in tests/analysis_fixtures.py);
the faces of a coarse actuated grid cut its circular edges by straight chords (12 samples per
turn: 4.5 % of the area lost), which the error must cover.
"""

from __future__ import annotations

import pytest

from pkm.analysis import analyze
from tests.analysis_fixtures import Arm2R

#: Largest error / measure allowed per grid (the chord error is about 10 %, 4.5 %, 1 % of the area).
RELATIVE = {8: 0.15, 12: 0.08, 24: 0.03}


@pytest.mark.parametrize("l2", [0.5, 1.0])
def test_arm_annulus_area_is_within_its_error_at_coarse_actuated_grids(tmp_path, l2):
    F = Arm2R(l2=l2)
    robot = F.load(tmp_path)
    exact = F.area()
    errors = []
    for grid, rel in RELATIVE.items():
        a = analyze(robot, "tip", grid=grid, refine=False)
        assert a.area_error is not None
        assert abs(a.workspace_area - exact) <= a.area_error, (grid, a.workspace_area, a.area_error, exact)
        assert a.area_error <= rel * a.workspace_area, (grid, a.area_error)
        assert a.occupancy.chord > 0  # the discretisation term is part of the error
        errors.append(a.area_error)
    assert errors == sorted(errors, reverse=True)  # a finer actuated grid, a smaller error
