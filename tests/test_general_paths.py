"""The general core paths (issue 20): the one Gram solve of the passive block against an
independent pseudo-inverse, and the Gram paths of forward and jacobian against the SVD
paths they replace, on the project's fixtures and the community robots."""

import warnings
from pathlib import Path

import numpy as np
import pytest

import pkm
from pkm.core.constraints import RANK_RTOL, gram_solve, passive_plan
from pkm.errors import PkmWarning

from . import closed_fixtures as F

ROBOTS = Path(__file__).resolve().parents[1].parent / "shared" / "robots"
#: (fixture or community robot, effector frame, reference)
FIXTURES = [
    ("coaxial_fivebar", "end_1", "world"),
    ("rssr", "rocker_tip", "world"),
    ("floating_fourbar_mjcf", "coupler_end", "base"),
    ("floating_leg_mjcf", "foot", "pelvis"),
]
COMMUNITY = [
    ("5bar_linkage", "effector", "world"),
    ("robot_delta", "effector", "world"),
    ("cassie_like", "foot", "world"),
    ("digit_like_2legs_6D", "foot", "world"),
]


class _Plan:
    """A passive plan built by the test (no rows dropped)."""

    def __init__(self, m, n):
        self.m, self.n, self.dual, self.gram = m, n, m <= n, True


@pytest.mark.parametrize("m, n, k", [(3, 5, 1), (5, 5, 2), (7, 4, 1), (12, 14, 5), (36, 36, 3)])
def test_gram_solve_is_the_pseudo_inverse_and_the_damped_least_squares(m, n, k):
    rng = np.random.default_rng(m * 100 + n)
    Jp = rng.normal(size=(m, n))
    B = rng.normal(size=(m, k)) if k > 1 else rng.normal(size=m)
    X, scale = gram_solve(_Plan(m, n), Jp, B)
    tol = 1e-14 * np.linalg.cond(Jp) ** 2  # the normal equations square the condition number
    np.testing.assert_allclose(X, np.linalg.pinv(Jp) @ B, rtol=0, atol=tol)
    assert scale == pytest.approx(float(np.sum(Jp * Jp)), rel=1e-14)
    lam = 0.3
    U, s, Vt = np.linalg.svd(Jp, full_matrices=False)
    damped = Vt.T @ ((s / (s * s + lam))[:, None] * (U.T @ B.reshape(m, -1)))
    Xd, _ = gram_solve(_Plan(m, n), Jp, B, lam)
    np.testing.assert_allclose(Xd.reshape(n, -1), damped, rtol=0, atol=tol)


@pytest.mark.parametrize("m, n", [(4, 6), (6, 4), (5, 5)])
def test_gram_solve_refuses_rank_deficient_blocks(m, n):
    """Dependent rows (dual) or columns (primal), exactly or within RANK_RTOL: None, so
    that the caller takes the SVD with its cut."""
    rng = np.random.default_rng(m + 10 * n)
    for eps in (0.0, 0.1 * RANK_RTOL):
        Jp = rng.normal(size=(m, n))
        if m <= n:
            Jp[-1] = Jp[0] + eps * rng.normal(size=n)
        else:
            Jp[:, -1] = Jp[:, 0] + eps * rng.normal(size=m)
        B = rng.normal(size=m)
        X, _ = gram_solve(_Plan(m, n), Jp, B)
        assert X is None


def _robots(tmp_path):
    out = []
    for name, frame, reference in FIXTURES:
        out.append((F.load(tmp_path, name), frame, reference))
    return out


def _community(name):
    folder = ROBOTS / name
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return pkm.load(folder / "robot.urdf", closures=folder / "robot.yaml", package_dirs=str(folder))


def _compare(robot, frame, reference, draws):
    """Forward from warm seeds (0.01 rad away: the same configurations to 1e-12) and from
    the neutral configuration (the same closure and frame; along idle motions the
    configuration may differ by rounding, which no step corrects), and the Jacobians,
    with the Gram paths and with the SVD paths."""
    import pinocchio as pin

    plan = passive_plan(robot)
    n = len(robot.actuated)
    rng = np.random.default_rng(n)
    cases = [np.zeros(n)] + [rng.uniform(-0.1, 0.1, n) for _ in range(draws)]
    closed = [robot.forward(a) for a in cases]
    seeds = []
    for q in closed:
        v = np.zeros(robot.model.nv)
        v[robot.passive_idx_v] = 0.01 * rng.choice([-1.0, 1.0], robot.passive_idx_v.size)
        seeds.append(pin.integrate(robot.model, q, v))

    def run():
        warm = [robot.forward(a, seed=s) for a, s in zip(cases, seeds, strict=True)]
        cold = [robot.forward(a) for a in cases]
        jac = [robot.jacobian(q, frame=frame, reference=reference, rows="xyz") for q in closed]
        return warm, cold, jac

    fast = run()
    saved = plan.gram
    plan.gram = False
    try:
        slow = run()
    finally:
        plan.gram = saved
    for qa, qb in zip(fast[0], slow[0], strict=True):
        np.testing.assert_allclose(qa, qb, rtol=0, atol=1e-12)
    for qa, qb in zip(fast[1], slow[1], strict=True):
        for q in (qa, qb):
            assert np.linalg.norm(robot.constraint_residual(q)) <= 1e-10
        np.testing.assert_allclose(robot.frame_position(qa, frame), robot.frame_position(qb, frame), atol=1e-12)
    for ja, jb in zip(fast[2], slow[2], strict=True):
        np.testing.assert_allclose(ja, jb, rtol=0, atol=1e-12)
    return plan


def test_gram_and_svd_paths_agree_on_the_fixtures(tmp_path):
    used = 0
    for robot, frame, reference in _robots(tmp_path):
        plan = _compare(robot, frame, reference, 3)
        used += plan.gram
    assert used  # at least one fixture takes the Gram path


@pytest.mark.skipif(not ROBOTS.is_dir(), reason=f"community robots not found at {ROBOTS}")
@pytest.mark.parametrize("name, frame, reference", COMMUNITY)
def test_gram_and_svd_paths_agree_on_the_community_robots(name, frame, reference):
    robot = _community(name)
    plan = _compare(robot, frame, reference, 2)
    assert plan.gram  # the Gram path is the one taken on these robots


def test_forward_many_and_jacobians_are_the_single_calls(tmp_path):
    """The batch entry points return what robot.forward and robot.jacobian return, sample
    by sample; unreachable samples are recorded, malformed input is refused."""
    from pkm import JointLimitError, PkmError

    for robot, frame, reference in _robots(tmp_path)[:2] + [(pkm.load("assisted_pkm"), "tool", "table")]:
        n = len(robot.actuated)
        rng = np.random.default_rng(5)
        A = np.array([np.clip(rng.uniform(-0.1, 0.1, n), robot.lower, robot.upper) for _ in range(6)])
        if robot.name.startswith("assisted"):
            A = np.column_stack([rng.uniform(0.6, 1.1, (6, 2)), rng.uniform(-1, 1, 6)])
        Q, solved = robot.forward_many(A)
        assert solved.all()
        for k in range(len(A)):
            np.testing.assert_array_equal(Q[k], robot.forward(A[k]))
        seed = robot.forward(A[0])
        Qs, _ = robot.forward_many(A, seeds=seed)
        for k in range(len(A)):
            np.testing.assert_array_equal(Qs[k], robot.forward(A[k], seed=seed))
        J = robot.jacobians(Q, frame=frame, reference=reference, rows="xyz")
        for k in range(len(A)):
            np.testing.assert_array_equal(J[k], robot.jacobian(Q[k], frame=frame, reference=reference, rows="xyz"))
    robot = pkm.load("assisted_pkm")
    Q, solved = robot.forward_many([[0.8, 0.9, 0.0], [1.5, 1.5, 0.0]])
    assert solved.tolist() == [True, False] and np.isnan(Q[1]).all() and np.isfinite(Q[0]).all()
    with pytest.raises(JointLimitError, match="rho3"):
        robot.forward_many([[0.8, 0.9, 0.0], [0.8, 0.9, 1.5]])
    with pytest.raises(PkmError, match="shape"):
        robot.forward_many([0.8, 0.9, 0.0])
    with pytest.raises(PkmError, match="sample 1"):
        robot.forward_many([[0.8, 0.9, 0.0], [0.8, np.nan, 0.0]])
    with pytest.raises(PkmError, match="seeds"):
        robot.forward_many([[0.8, 0.9, 0.0]], seeds=np.zeros(3))


def _warm_cases(robot, draws):
    import pinocchio as pin

    n = len(robot.actuated)
    rng = np.random.default_rng(n + 1)
    out = []
    for a in [np.zeros(n)] + [rng.uniform(-0.1, 0.1, n) for _ in range(draws)]:
        q = robot.forward(a)
        v = np.zeros(robot.model.nv)
        v[robot.passive_idx_v] = 0.01 * rng.choice([-1.0, 1.0], robot.passive_idx_v.size)
        out.append((a, pin.integrate(robot.model, q, v)))
    return out


def _direct_and_stacked(robot, draws):
    """Forward solves (warm and from neutral) with J_p written straight from Pinocchio's
    constraint Jacobians (the default where it applies) and with the stacked Jacobian
    whose passive columns the step takes (the general layout): the same configurations
    to 1e-12. Returns whether the direct layout applied."""
    from pkm.core import forward as fw

    b = robot.buffers()
    cases = _warm_cases(robot, draws)
    b.solver = fw._solver_state(robot, b)
    direct = bool(b.solver[6][0])
    fast = [robot.forward(a, seed=s) for a, s in cases] + [robot.forward(a) for a, _ in cases]
    b.solver = fw._solver_state(robot, b, direct=False)
    try:
        slow = [robot.forward(a, seed=s) for a, s in cases] + [robot.forward(a) for a, _ in cases]
    finally:
        b.solver = None
    for qa, qb in zip(fast, slow, strict=True):
        np.testing.assert_allclose(qa, qb, rtol=0, atol=1e-12)
        assert np.linalg.norm(robot.constraint_residual(qa)) <= 1e-10
    return direct


def test_direct_passive_block_is_the_stacked_path_on_the_fixtures(tmp_path):
    used = [_direct_and_stacked(robot, 3) for robot, _, _ in _robots(tmp_path)]
    assert any(used) and not all(used)  # both layouts are exercised by the fixtures


@pytest.mark.skipif(not ROBOTS.is_dir(), reason=f"community robots not found at {ROBOTS}")
@pytest.mark.parametrize("name", ["cassie_like", "digit_like_2legs_6D"])
def test_direct_passive_block_is_the_stacked_path_on_the_community_robots(name):
    assert _direct_and_stacked(_community(name), 2)


def test_gram_solve_with_reused_work_is_the_fresh_solve():
    """The per-thread Gram buffers (GramWork) give the numbers of a fresh solve, call after
    call, damped or not, on both sides (no state is carried from one call to the next)."""
    from pkm.core.constraints import GramWork

    rng = np.random.default_rng(3)
    for m, n in ((5, 8), (8, 5)):
        plan = _Plan(m, n)
        work = GramWork(plan)
        for lam in (0.0, 0.7, 0.0, 1e-3):
            Jp = rng.normal(size=(m, n))
            B = rng.normal(size=m)
            X, s = gram_solve(plan, Jp, B, lam, work=work, b2=float(B @ B))
            Y, t = gram_solve(plan, Jp, B, lam)
            np.testing.assert_array_equal(X, Y)
            assert s == t
            with np.errstate(all="ignore"):
                Z, _ = gram_solve(plan, Jp, B, lam, work=work, quiet=True)
            np.testing.assert_array_equal(Z, Y)
