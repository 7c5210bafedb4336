"""Benchmark of the general closed-loop core (issue 20) against a plain Gauss-Newton on Pinocchio.

One process, interleaved rounds (pkm, then the baseline, on the same cases, round after
round; medians over the rounds), so that both see the same load. Rows:

- ``cassie_like`` and ``digit_like_2legs_6D`` (../shared/robots, skipped when absent):
  warm ``robot.forward`` (seed 0.01 rad away in every passive coordinate) [<= 70 / 280 us],
  ``robot.forward`` from the neutral configuration (50 draws within +-0.1 rad of the
  actuators) [<= 0.7 / 6 ms, 0 failures], ``robot.jacobian`` (foot in world, xyz)
  [<= 60 / 110 us]; the baseline: :class:`PlainGaussNewton` (full Gauss-Newton steps by
  ``np.linalg.lstsq`` on Pinocchio's stacked constraint Jacobian, ``pin.integrate``,
  buffers reused) and :func:`plain_jacobian` (the same stack, ``np.linalg.pinv``);
- the paper's assisted PKM: warm forward [<= 15 us], Jacobian [<= 7 us] against the same
  baselines;
- ``pkm.paper.batch.kappa_map(resolution=1000)`` [<= 30 ms] against the previous
  implementation (:func:`previous_kappa_map`, kept here as it was);
- the warm forward rows again at the closure tolerance 1e-10 of the issue's placo
  comparison (both solvers);
- the community robots' warm forward with the compiled lane (pkm.core.native) against
  the same calls with it off (``pkm.core.forward._NATIVE``), the same configurations
  asserted to 1e-12;
- ``pkm.analysis.analyze`` on the fixtures' 3-motor Delta at grid 30 [<= 5 s] (no baseline;
  ``--no-delta`` skips it).

Run: ``python bench/bench_general.py [--rounds N] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine  # noqa: E402

import pkm  # noqa: E402
from pkm.errors import PkmWarning  # noqa: E402

ROBOTS = Path(__file__).resolve().parents[1].parent / "shared" / "robots"


class PlainGaussNewton:
    """The straightforward closed-loop forward kinematics on Pinocchio: full Gauss-Newton
    steps ``dq_p = -lstsq(J_p, r)`` (minimum norm) on the stacked residual and Pinocchio's
    constraint Jacobian, ``pin.integrate``, until |r| <= tol; one Data reused."""

    def __init__(self, robot):
        self.model = robot.model
        self.data = robot.model.createData()
        self.cms = list(robot.constraint_models)
        self.cds = [cm.createData() for cm in self.cms]
        self.act = robot.actuated_idx_q
        self.pas = robot.passive_idx_v

    def solve(self, actuated, seed, tol=1e-12, max_iter=100):
        model, data = self.model, self.data
        q = np.array(seed, float)
        q[self.act] = actuated
        dv = np.zeros(model.nv)
        for _ in range(max_iter):
            pin.computeJointJacobians(model, data, q)
            r, J = [], []
            for cm, cd in zip(self.cms, self.cds, strict=True):
                cm.calc(model, data, cd)
                r.append(cd.constraint_position_error.copy())
                J.append(pin.getConstraintJacobian(model, data, cm, cd))
            r, J = np.concatenate(r), np.vstack(J)
            if float(r @ r) <= tol * tol:
                return q
            dv[self.pas] = -np.linalg.lstsq(J[:, self.pas], r, rcond=None)[0]
            q = pin.integrate(model, q, dv)
        raise RuntimeError("no convergence")


def plain_jacobian(robot, gn: PlainGaussNewton, q, frame, rows=(0, 1, 2)):
    """Closed-loop Jacobian of ``frame`` in the world, straightforwardly: stacked constraint
    Jacobian, ``np.linalg.pinv`` of its passive block, LOCAL_WORLD_ALIGNED frame Jacobian."""
    model, data = gn.model, gn.data
    pin.computeJointJacobians(model, data, q)
    J = []
    for cm, cd in zip(gn.cms, gn.cds, strict=True):
        cm.calc(model, data, cd)
        J.append(pin.getConstraintJacobian(model, data, cm, cd))
    Jc = np.vstack(J)
    act = robot.actuated_idx_v
    S = np.zeros((model.nv, act.size))
    S[act, np.arange(act.size)] = 1.0
    S[gn.pas] = -np.linalg.pinv(Jc[:, gn.pas]) @ Jc[:, act]
    Jf = pin.getFrameJacobian(model, data, model.getFrameId(frame), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return Jf[list(rows)] @ S


def previous_kappa_map(resolution):
    """kappa_map as it was before issue 20 (whole-chunk temporaries, np.where everywhere)."""
    from pkm.paper.analytic import working_mode_rho
    from pkm.paper.batch import bounding_box
    from pkm.paper.frames import slider_axes_world

    d = pkm.Design()
    n = resolution
    xmin, xmax, ymin, ymax = bounding_box(d)
    x, y = np.linspace(xmin, xmax, n), np.linspace(ymin, ymax, n)
    inside, ko_all, kop_all = np.empty((n, n), bool), np.empty((n, n)), np.empty((n, n))
    r1, r2, r3 = slider_axes_world(d)
    L = d.length
    (lo1, hi1), (lo2, hi2) = d.rho_limits[:2]
    rows = max(1, (1 << 16) // n)
    for a0 in range(0, n, rows):
        b0 = min(a0 + rows, n)
        cx = np.broadcast_to(x, (b0 - a0, n)).ravel()
        cy = np.repeat(y[a0:b0], n)
        cc = cx * cx + cy * cy
        ok = np.ones(cx.shape, bool)
        rhos = []
        for r, lo, hi in ((r1, lo1, hi1), (r2, lo2, hi2)):
            rho, reach = working_mode_rho(L, cc, cx * r[0] + cy * r[1])
            ok &= reach
            ok &= (rho >= lo) & (rho <= hi)
            rhos.append(rho)
        p1, p2 = rhos
        r4x, r4y = (cx - p1 * r1[0]) / L, (cy - p1 * r1[1]) / L
        r5x, r5y = (cx - p2 * r2[0]) / L, (cy - p2 * r2[1]) / L
        s = r4x * r5y - r4y * r5x
        ok &= s > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            ds = 1.0 / np.where(ok, s, 1.0)
        ca = -(r1[0] * r4x + r1[1] * r4y) * ds
        cb = -(r2[0] * r5x + r2[1] * r5y) * ds
        a1, b1 = -r5y * ca, r5x * ca
        a2, b2 = r4y * cb, -r4x * cb
        p, qq = -r3[0], -r3[1]
        m12 = a1 * b2 - a2 * b1
        ko = a1 * a1 + a2 * a2 + b1 * b1 + b2 * b2
        k11, k22, k12 = a1 * a1 + a2 * a2, b1 * b1 + b2 * b2, a1 * b1 + a2 * b2
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = 0.5 * (ko + np.sqrt((k11 - k22) ** 2 + 4.0 * k12 * k12))
            kap_o = np.where(m12 * m12 > 0, lam / np.abs(m12), np.inf)
            k11 += p * p
            k22 += qq * qq
            k12 += p * qq
            m13, m23 = a1 * qq - p * b1, a2 * qq - p * b2
            det_op = m12 * m12 + m13 * m13 + m23 * m23
            lam = 0.5 * (k11 + k22 + np.sqrt((k11 - k22) ** 2 + 4.0 * k12 * k12))
            kap_op = np.where(det_op > 0, lam / np.sqrt(det_op), np.inf)
        inside[a0:b0].reshape(-1)[:] = ok
        ko_all[a0:b0].reshape(-1)[:] = np.where(ok, kap_o, np.nan)
        kop_all[a0:b0].reshape(-1)[:] = np.where(ok, kap_op, np.nan)
    return inside, ko_all, kop_all


def _load(name):
    folder = ROBOTS / name
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return pkm.load(folder / "robot.urdf", closures=folder / "robot.yaml", package_dirs=str(folder))


#: The clock of the figures: CPU time of this process (``--clock cpu``, the default: the
#: machine is shared, and wall time then measures the other jobs too) or wall time.
CLOCK = {"timer": time.process_time}


def _ok(fn):
    try:
        return bool(fn() is not False)
    except (pkm.PkmError, RuntimeError, np.linalg.LinAlgError):
        return False


def _run(fn, number):
    """Time (s) per call of ``number`` calls of fn, failures not raised."""
    timer = CLOCK["timer"]
    t0 = timer()
    for _ in range(number):
        _ok(fn)
    return (timer() - t0) / number


def _interleaved(cases, ours, theirs, rounds, number=1):
    """Per round and case: ``number`` calls of ours, then ``number`` of theirs. Medians
    (s per call) over rounds and cases, and failure counts (checked once, untimed)."""
    fails_a = sum(not _ok(lambda c=c: ours(c)) for c in cases)
    fails_b = sum(not _ok(lambda c=c: theirs(c)) for c in cases)
    t_a, t_b = [], []
    for _ in range(rounds):
        for c in cases:
            t_a.append(_run(lambda c=c: ours(c), number))
            t_b.append(_run(lambda c=c: theirs(c), number))
    return statistics.median(t_a), statistics.median(t_b), fails_a, fails_b


def _closes(robot, q):
    return float(np.linalg.norm(robot.constraint_residual(q))) <= 1e-10


def _python_q(robot, fwd, a, seed):
    """robot.forward(a, seed=seed) with the compiled lane off."""
    fwd._NATIVE = False
    try:
        return robot.forward(a, seed=seed)
    finally:
        fwd._NATIVE = True


def bench_robot(robot, frame, rng, rounds, n_cold=50, warm_number=20):
    gn = PlainGaussNewton(robot)
    n = len(robot.actuated)
    draws = [rng.uniform(-0.1, 0.1, n) for _ in range(n_cold)]
    warm = []
    for a in draws[:10]:
        q = robot.forward(a)
        v = np.zeros(robot.model.nv)
        v[robot.passive_idx_v] = 0.01 * rng.choice([-1.0, 1.0], robot.passive_idx_v.size)
        warm.append((a, q, pin.integrate(robot.model, q, v)))
    for a, _, s in warm:  # both close to the same configuration from the warm seeds
        assert np.abs(robot.forward(a, seed=s) - gn.solve(a, s)).max() < 1e-9
    rows = []
    w = _interleaved(
        warm,
        lambda c: robot.forward(c[0], seed=c[2]) is not None,
        lambda c: gn.solve(c[0], c[2]) is not None,
        rounds,
        warm_number,
    )
    rows.append(("warm forward (seed 0.01 away)", *w))
    w10 = _interleaved(  # the closure tolerance of the comparison with placo (1e-10 m)
        warm,
        lambda c: robot.forward(c[0], seed=c[2], tol=1e-10) is not None,
        lambda c: gn.solve(c[0], c[2], tol=1e-10) is not None,
        rounds,
        warm_number,
    )
    rows.append(("warm forward, tol 1e-10", *w10))
    import pkm.core.forward as fwd

    def python_path(c):  # the same forward with the compiled lane off (pkm.core.forward._NATIVE)
        fwd._NATIVE = False
        try:
            return robot.forward(c[0], seed=c[2]) is not None
        finally:
            fwd._NATIVE = True

    for a, _, s in warm:  # the lane and the Python path give the same configuration
        assert np.abs(robot.forward(a, seed=s) - np.asarray(_python_q(robot, fwd, a, s))).max() <= 1e-12
    lane = _interleaved(warm, lambda c: robot.forward(c[0], seed=c[2]) is not None, python_path, rounds, warm_number)
    rows.append(("warm forward: lane (pkm) vs Python path (baseline)", *lane))
    neutral = pin.neutral(robot.model)

    def seed_of(a):
        q = neutral.copy()
        q[robot.actuated_idx_q] = a
        return q

    c = _interleaved(
        draws,
        lambda a: _closes(robot, robot.forward(a)),
        lambda a: _closes(robot, gn.solve(a, seed_of(a))),
        max(1, rounds // 3),
    )
    rows.append((f"forward from neutral ({n_cold} draws)", *c))
    for _, q, _ in warm:
        Jp = plain_jacobian(robot, gn, q, frame)
        assert np.abs(robot.jacobian(q, frame=frame, reference="world", rows="xyz") - Jp).max() < 1e-9
    j = _interleaved(
        warm,
        lambda c: robot.jacobian(c[1], frame=frame, reference="world", rows="xyz") is not None,
        lambda c: plain_jacobian(robot, gn, c[1], frame) is not None,
        rounds,
        warm_number,
    )
    rows.append((f"jacobian ({frame} in world, xyz)", *j))
    return rows


def bench_paper(rng, rounds):
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_jacobian import straightforward_jacobian

    robot = pkm.load("assisted_pkm")
    gn = PlainGaussNewton(robot)
    cases = []
    for _ in range(32):
        a = np.array([rng.uniform(0.6, 1.1), rng.uniform(0.6, 1.1), rng.uniform(-1, 1)])
        q = robot.forward(a)
        v = np.zeros(robot.model.nv)
        v[robot.passive_idx_v] = 0.01 * rng.choice([-1.0, 1.0], robot.passive_idx_v.size)
        cases.append((a, q, pin.integrate(robot.model, q, v)))
    w = _interleaved(cases, lambda c: robot.forward(c[0], seed=c[2]), lambda c: gn.solve(c[0], c[2]), rounds, 50)
    j = _interleaved(cases, lambda c: robot.jacobian(c[1]), lambda c: straightforward_jacobian(robot, c[1]), rounds, 50)
    return [("warm forward", *w), ("jacobian (tool in table, xy)", *j)]


def bench_kappa(rounds):
    from pkm.paper.batch import kappa_map

    m = kappa_map(1000)
    inside, ko, kop = previous_kappa_map(1000)
    assert np.array_equal(m.inside, inside)
    assert np.allclose(m.kappa_op[inside], kop[inside], rtol=1e-12, atol=0)
    assert np.allclose(m.kappa_o[inside], ko[inside], rtol=1e-12, atol=0)
    return [
        (
            "kappa_map(resolution=1000)",
            *_interleaved([None], lambda _: kappa_map(1000), previous_kappa_map_1000, rounds),
        )
    ]


def previous_kappa_map_1000(_=None):
    return previous_kappa_map(1000)


def bench_delta(repeats=2):
    """CPU time (s) of ``pkm.analysis.analyze`` on the 3-motor Delta of the test fixtures
    (``tests/parallel_fixtures.py``: ``delta_robot``) at grid 30 (27 000 samples, rows xyz,
    no refinement), the best of ``repeats`` runs, and the samples with a kappa (solved)."""
    import tempfile

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from pkm.analysis import analyze
    from tests.parallel_fixtures import delta_robot

    with tempfile.TemporaryDirectory() as tmp:
        robot = delta_robot(Path(tmp))
        times = []
        for _ in range(repeats):
            t0 = CLOCK["timer"]()
            res = analyze(robot, robot.task.frame, robot.task.reference, "xyz", grid=30, refine=False)
            times.append(CLOCK["timer"]() - t0)
    kappa = getattr(res, "kappa", None)  # nan where not solved
    return min(times), (int(np.sum(~np.isnan(kappa))) if kappa is not None else None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu")
    ap.add_argument("--no-delta", action="store_true", help="skip the Delta analysis (grid 30, ~5 s)")
    args = ap.parse_args(argv)
    CLOCK["timer"] = time.process_time if args.clock == "cpu" else time.perf_counter
    rng = np.random.default_rng(0)
    table = []
    with open("/proc/loadavg") if os.path.exists("/proc/loadavg") else open(os.devnull) as f:
        load_before = f.read().strip()
    table += [("assisted_pkm: " + n, *v) for n, *v in bench_paper(rng, args.rounds)]
    table += bench_kappa(args.rounds)
    if ROBOTS.is_dir():
        for name in ("cassie_like", "digit_like_2legs_6D"):
            robot = _load(name)
            table += [(f"{name}: " + n, *v) for n, *v in bench_robot(robot, "foot", rng, args.rounds)]
    else:
        print(f"(community robots not found at {ROBOTS}: their rows are skipped)")
    delta = None if args.no_delta else bench_delta()
    with open("/proc/loadavg") if os.path.exists("/proc/loadavg") else open(os.devnull) as f:
        load_after = f.read().strip()
    print(f"machine: {machine()}; /proc/loadavg before: {load_before}, after: {load_after}; clock: {args.clock}")
    print(f"{'what':58s} {'pkm':>10s} {'baseline':>10s} {'ratio':>7s} {'fails':>11s}")
    for name, ta, tb, fa, fb in table:
        unit, k = ("ms", 1e3) if max(ta, tb) > 2e-3 else ("us", 1e6)
        print(f"{name:58s} {ta * k:8.1f}{unit} {tb * k:8.1f}{unit} {tb / ta:6.2f}x {fa:5d}/{fb:<5d}")
    if delta is not None:
        print(f"{'delta (fixture): analyze grid 30, xyz, no refine':58s} {delta[0]:8.2f}s  (solved: {delta[1]})")
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "machine": machine(),
                    "loadavg": [load_before, load_after],
                    "clock": args.clock,
                    "delta_analyze_grid30_s": None if delta is None else delta[0],
                    "rows": [
                        {"name": n, "pkm_s": a, "baseline_s": b, "ratio": b / a, "fails_pkm": fa, "fails_baseline": fb}
                        for n, a, b, fa, fb in table
                    ],
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
