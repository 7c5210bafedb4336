"""Velocity-error study (docs/model.md section 8)."""

import numpy as np
import pytest

from pkm import PkmError
from pkm.reproduction.cases import case
from pkm.reproduction.error_study import RHO_P, error_study


@pytest.mark.parametrize("n", [1, 2, 3])
def test_matches_direct_evaluation_of_J_rho_p(n):
    J = case(n).J_op
    st = error_study(J)
    np.testing.assert_allclose(st.abs_error, np.linalg.norm(J @ np.array(RHO_P)), rtol=1e-12)
    # ratio: (eps/|x_r|) / (|rho_p| / |J^+ x_r|)
    x = 100 * np.stack([np.cos(st.alpha), np.sin(st.alpha)], -1)
    rr = np.linalg.norm(x @ np.linalg.pinv(J).T, axis=1)
    np.testing.assert_allclose(st.ratio, st.abs_error / 100 * rr / np.linalg.norm(RHO_P), rtol=1e-12)


def test_paper_reading_of_fig_11():
    e = {n: error_study(case(n).J_op).abs_error for n in (1, 2, 3)}
    assert np.all(e[3] < e[2]) and np.all(e[2] < e[1])
    assert np.all(np.abs(e[2] - e[3]) < np.abs(e[2] - e[1]))
    assert np.linalg.norm(RHO_P) == pytest.approx(0.866, abs=5e-4)


def test_isotropic_cases_have_constant_ratio():
    for n in (2, 3):
        r = error_study(case(n).J_op).ratio
        assert r.max() - r.min() < 1e-12
    r1 = error_study(case(1).J_op).ratio
    assert r1.max() - r1.min() > 0.1


def test_bad_J():
    with pytest.raises(PkmError):
        error_study(np.ones((3, 3)))
