"""Benchmark: batch kinematics (issue targets in brackets), each against its baseline, one process.

- kappa_map(resolution=1000), CPU time, interleaved round after round with the previous
  implementation (:func:`previous_kappa_map`, commit 29dc35f, kept here: the inside test
  over the whole grid) [<= 30 ms, issue 20]; results checked equal first.
- kappa_map(resolution=1000): 10^6 points, IK + J_op + kappa for the PKM and the
  assisted PKM [<= 0.3 s, <= 400 MB]; baselines: the trig-based numpy path
  (pkm.paper.batch.evaluate_points on the same grid) and a per-point closed-form loop
  (timed on 2000 points, extrapolated).
- generic J_op per configuration [<= 10 us]: pkm.paper.batch.generic_jacobians vs
  robot.jacobian per call vs the straightforward version of bench_jacobian.py.
- closed-loop FK from a nearby seed [<= 60 us]: robot.forward vs a
  straightforward Newton (vstack, lstsq, pin.integrate).

Run: python bench/bench_batch.py [--rounds N] [--json FILE]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_jacobian import straightforward_jacobian  # noqa: E402
from common import machine, median_time, peak_memory_mb  # noqa: E402

import pkm  # noqa: E402
from pkm.paper.analytic import gammas, inverse_rho, working_mode_rho  # noqa: E402
from pkm.paper.batch import _kappa_values, bounding_box, evaluate_points, generic_jacobians, kappa_map  # noqa: E402
from pkm.paper.closed_form import J_op, kappa  # noqa: E402
from pkm.paper.frames import slider_axes_world  # noqa: E402


def previous_kappa_map(resolution, design):
    """kappa_map's loop as it was at commit 29dc35f (the baseline of issue 20's last step):
    chunks of 2^14 points over the whole grid, the inside test (reach and both limits per
    axis, allocating in working_mode_rho) at every point, kappas at the inside points.

    Returns:
        (inside, kappa_o, kappa_op) over the grid of :func:`kappa_map`.
    """
    n = resolution
    xmin, xmax, ymin, ymax = bounding_box(design)
    x, y = np.linspace(xmin, xmax, n), np.linspace(ymin, ymax, n)
    inside = np.empty((n, n), bool)
    ko, kop = np.full((n, n), np.nan), np.full((n, n), np.nan)
    r1, r2, _ = slider_axes_world(design)
    L = design.length
    x2 = x * x
    rows = max(1, (1 << 14) // n)
    for a in range(0, n, rows):
        b = min(a + rows, n)
        yy = y[a:b, None]
        cc = x2 + yy * yy
        ok = inside[a:b]
        ok[...] = True
        rhos = []
        for r, (lo, hi) in zip((r1, r2), design.rho_limits[:2], strict=True):
            cr = x * r[0]
            cr = cr + yy * r[1]
            rho, reach = working_mode_rho(L, cc, cr)
            ok &= reach
            ok &= rho >= lo
            ok &= rho <= hi
            rhos.append(rho)
        idx = np.flatnonzero(ok)
        if not idx.size:
            continue
        i, j = np.divmod(idx, n)
        mode, kap_o, kap_op = _kappa_values(design, x[j], y[a + i], rhos[0].ravel()[idx], rhos[1].ravel()[idx])
        flat = ok.reshape(-1)
        flat[idx[~mode]] = False
        idx = idx[mode]
        ko[a:b].reshape(-1)[idx] = kap_o
        kop[a:b].reshape(-1)[idx] = kap_op
    return inside, ko, kop


def interleaved_kappa_map(rounds, resolution=1000):
    """CPU medians (s) of kappa_map and :func:`previous_kappa_map`, alternating call by call
    in this process, after checking both give the same mask and kappas (to 1e-12)."""
    d = pkm.Design()
    m = kappa_map(resolution)
    inside, ko, kop = previous_kappa_map(resolution, d)
    assert np.array_equal(m.inside, inside)
    for got, ref in ((m.kappa_o, ko), (m.kappa_op, kop)):
        assert np.array_equal(np.isinf(got), np.isinf(ref)) and np.isnan(got[~inside]).all()
        fin = inside & np.isfinite(ref)
        assert np.allclose(got[fin], ref[fin], rtol=1e-12, atol=0)
    t_new, t_old = [], []
    for _ in range(rounds):
        t0 = time.process_time()
        kappa_map(resolution)
        t_new.append(time.process_time() - t0)
        t0 = time.process_time()
        previous_kappa_map(resolution, d)
        t_old.append(time.process_time() - t0)
    return statistics.median(t_new), statistics.median(t_old)


def straightforward_forward(robot, rho, seed, tol=1e-12, max_iter=50):
    """Baseline Newton: stacked constraint Jacobian, lstsq, pin.integrate, name lookups per call."""
    model = robot.model
    data = model.createData()
    cds = [cm.createData() for cm in robot.constraint_models]
    q = seed.copy()
    ids = [model.joints[model.getJointId(n)].idx_q for n in robot.actuated]
    q[ids] = rho
    pas = [i for i in range(model.nv) if i not in [model.joints[model.getJointId(n)].idx_v for n in robot.actuated]]
    for _ in range(max_iter):
        pin.computeJointJacobians(model, data, q)
        J, r = [], []
        for cm, cd in zip(robot.constraint_models, cds, strict=True):
            cm.calc(model, data, cd)
            J.append(pin.getConstraintJacobian(model, data, cm, cd))
            r.append(np.array(cd.constraint_position_error))
        J, r = np.vstack(J), np.concatenate(r)
        if np.linalg.norm(r) <= tol:
            return q
        dv = np.zeros(model.nv)
        dv[pas] = -np.linalg.lstsq(J[:, pas], r, rcond=None)[0]
        q = pin.integrate(model, q, dv)
    raise RuntimeError("no convergence")


def per_point_kappa(design, C):
    rho = inverse_rho(design, C, strict=False)
    g2, g3 = gammas(design, rho[0], rho[1], C)
    J = J_op(design.gamma1, g2, g3)
    return kappa(J), kappa(J[:, :2])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--rounds", type=int, default=21, help="interleaved rounds of the kappa_map A/B (default 21)")
    args = ap.parse_args(argv)
    rows = []

    # kappa_map against its previous implementation, CPU time, interleaved
    load0 = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
    t_new, t_old = interleaved_kappa_map(args.rounds)
    load1 = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
    print(f"/proc/loadavg before {' '.join(load0)}, after {' '.join(load1)}")
    rows += [
        ("kappa_map(1000), CPU, interleaved", t_new, "s", t_old / t_new, 1e6 / t_new, float("nan")),
        ("  baseline: previous implementation", t_old, "s", 1.0, 1e6 / t_old, float("nan")),
    ]

    # kappa_map
    d = pkm.Design()
    t_map = median_time(lambda: kappa_map(1000), 1, repeat=7)
    mem_map = peak_memory_mb(lambda: kappa_map(1000))
    xmin, xmax, ymin, ymax = bounding_box(d)
    C = np.stack(np.meshgrid(np.linspace(xmin, xmax, 1000), np.linspace(ymin, ymax, 1000)), -1)
    t_trig = median_time(lambda: evaluate_points(d, C), 1, repeat=3)
    mem_trig = peak_memory_mb(lambda: evaluate_points(d, C))
    inside = evaluate_points(d, C)["inside"].reshape(-1)
    pts = C.reshape(-1, 2)[inside][::300][:2000]
    t0 = time.perf_counter()
    for p in pts:
        per_point_kappa(d, p)
    t_loop = (time.perf_counter() - t0) / len(pts) * 1e6  # s for 10^6 points
    rows += [
        ("kappa_map(1000), 10^6 points", t_map, "s", t_trig / t_map, 1e6 / t_map, mem_map),
        ("  baseline: evaluate_points (trig numpy)", t_trig, "s", 1.0, 1e6 / t_trig, mem_trig),
        ("  baseline: per-point loop (extrapolated)", t_loop, "s", t_trig / t_loop, 1e6 / t_loop, float("nan")),
    ]

    # generic J_op per configuration
    robot = pkm.load("assisted_pkm")
    rng = np.random.default_rng(0)
    Q = np.array(
        [robot.forward([rng.uniform(0.6, 1.1), rng.uniform(0.6, 1.1), rng.uniform(-1, 1)]) for _ in range(2000)]
    )
    t_batch = median_time(lambda: generic_jacobians(robot, Q), 1, repeat=7) / len(Q)
    it = itertools.cycle(Q)
    t_single = median_time(lambda: robot.jacobian(next(it)), 4000)
    t_straight = median_time(lambda: straightforward_jacobian(robot, next(it)), 2000)
    rows += [
        ("generic J_op, batch path (per config)", t_batch, "us", t_straight / t_batch, 1 / t_batch, float("nan")),
        ("generic J_op, robot.jacobian per call", t_single, "us", t_straight / t_single, 1 / t_single, float("nan")),
        ("  baseline: straightforward per call", t_straight, "us", 1.0, 1 / t_straight, float("nan")),
    ]

    # FK from a nearby seed
    seeds = [(q[[0, 2, 4]] + np.array([0.01, -0.01, 0.0]), q) for q in Q[:200]]
    it2 = itertools.cycle(seeds)
    t_fk = median_time(lambda: robot.forward(*next(it2)), 2000)
    t_fk0 = median_time(lambda: straightforward_forward(robot, *next(it2)), 1000)
    rows += [
        ("closed-loop FK, nearby seed (Newton)", t_fk, "us", t_fk0 / t_fk, 1 / t_fk, float("nan")),
        ("  baseline: straightforward Newton", t_fk0, "us", 1.0, 1 / t_fk0, float("nan")),
    ]

    print(f"machine: {machine()}; medians of repeated runs, same process")
    print(f"{'what':44s} {'median':>12s} {'ratio':>8s} {'per second':>12s} {'peak MB':>8s}")
    for name, t, unit, ratio, rate, mem in rows:
        shown = (f"{t:.3f} s" if t >= 0.1 else f"{t * 1e3:.1f} ms") if unit == "s" else f"{t * 1e6:.2f} us"
        print(f"{name:44s} {shown:>12s} {ratio:8.3g}x {rate:12.0f} {'' if math.isnan(mem) else f'{mem:8.1f}'}")
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "machine": machine(),
                    "rows": [
                        {
                            "name": n,
                            "median": t,
                            "unit": u,
                            "ratio_to_baseline": r,
                            "per_second": p,
                            "peak_mb": None if math.isnan(m) else m,
                        }
                        for n, t, u, r, p, m in rows
                    ],
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
