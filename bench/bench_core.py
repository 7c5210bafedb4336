"""Benchmark of the generic closed-loop core: one Jacobian, warm and cold forward kinematics.

Rows (medians of repeated runs, each with its straightforward baseline in the same process):

- ``robot.jacobian(q)`` on ``pkm.load("assisted_pkm")`` [target <= 10 us] vs
  ``straightforward_jacobian`` (bench_jacobian.py);
- warm ``robot.forward`` (seed 0.01 away in every passive coordinate) [<= 20 us] vs
  ``straightforward_forward`` (bench_batch.py: stacked Jacobian, lstsq, pin.integrate);
- forward from the neutral configuration (no seed: the robot's default seed; and an
  explicit neutral seed for the paper's machine), counting failures: the bundled
  five-bar over 50 reachable actuator pairs, the paper's machine, the community
  robots of ../shared/robots when present (actuators at 0 and small offsets);
- the same three figures for the 12-motor biped ``digit_like_2legs_6D``.

Run: python bench/bench_core.py [--json FILE] [--quick]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_batch import straightforward_forward  # noqa: E402
from bench_jacobian import straightforward_jacobian  # noqa: E402
from common import cpu_time, machine, median_time  # noqa: E402

import pkm  # noqa: E402
from pkm.describe.fivebar import FiveBar  # noqa: E402
from pkm.errors import PkmWarning  # noqa: E402

ROBOTS = Path(__file__).resolve().parents[1].parent / "shared" / "robots"


def _warm_cases(robot, actuated, n, rng):
    """(actuated, seed) pairs: seeds 0.01 away from the closed configuration in every passive coordinate."""
    out = []
    for a in actuated[:n]:
        q = robot.forward(a)
        v = np.zeros(robot.model.nv)
        v[robot.passive_idx_v] = 0.01 * rng.choice([-1.0, 1.0], robot.passive_idx_v.size)
        out.append((np.asarray(a, float), pin.integrate(robot.model, q, v)))
    return out


def _cold(robot, cases, seed_fn=None):
    """Median time (s) and failures of forward from the neutral configuration over cases."""
    times, fails = [], 0
    for a in cases:
        seed = None if seed_fn is None else seed_fn(a)
        t0 = time.perf_counter()
        try:
            q = robot.forward(a, seed=seed)
            ok = np.linalg.norm(robot.constraint_residual(q)) <= 1e-10
        except pkm.PkmError:
            ok = False
        times.append(time.perf_counter() - t0)
        fails += not ok
    return statistics.median(times), fails


def _fivebar_pairs(n, rng):
    fb, out = FiveBar(), []
    while len(out) < n:
        q1, q2 = rng.uniform(-math.pi, math.pi, 2)
        try:
            fb.forward(q1, q2)
        except pkm.UnreachableError:
            continue
        e1, e2 = fb.elbows(q1, q2)
        if fb.l2**2 - float((e2 - e1) @ (e2 - e1)) / 4 > 1e-3:
            out.append(np.array([q1, q2]))
    return out


def _load_community(name):
    folder = ROBOTS / name
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return pkm.load(folder / "robot.urdf", closures=folder / "robot.yaml", package_dirs=str(folder))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    args = ap.parse_args(argv)
    number = 300 if args.quick else 3000
    rng = np.random.default_rng(0)
    rows = []

    robot = pkm.load("assisted_pkm")
    rhos = [[rng.uniform(0.6, 1.1), rng.uniform(0.6, 1.1), rng.uniform(-1, 1)] for _ in range(64)]
    qs = [robot.forward(a) for a in rhos]
    for q in qs:
        assert np.allclose(straightforward_jacobian(robot, q), robot.jacobian(q), atol=1e-12)
    it = itertools.cycle(qs)
    t_j = median_time(lambda: robot.jacobian(next(it)), number)
    t_j0 = median_time(lambda: straightforward_jacobian(robot, next(it)), number)
    c_j = cpu_time(lambda: robot.jacobian(next(it)), number)
    c_j0 = cpu_time(lambda: straightforward_jacobian(robot, next(it)), number)
    rows += [
        ("assisted_pkm: robot.jacobian(q)", t_j, t_j0 / t_j, 0, "<= 10 us"),
        ("  baseline: straightforward_jacobian", t_j0, 1.0, 0, ""),
        ("  the same, CPU time: robot.jacobian(q)", c_j, c_j0 / c_j, 0, "<= 10 us"),
        ("  the same, CPU time: straightforward_jacobian", c_j0, 1.0, 0, ""),
    ]

    warm = _warm_cases(robot, rhos, 64, rng)
    for a, s in warm:
        assert np.allclose(robot.forward(a, seed=s), straightforward_forward(robot, a, s), atol=1e-9)
    it2 = itertools.cycle(warm)
    t_f = median_time(lambda: robot.forward(*next(it2)), number)
    t_f0 = median_time(lambda: straightforward_forward(robot, *next(it2)), number // 3)
    c_f = cpu_time(lambda: robot.forward(*next(it2)), number)
    c_f0 = cpu_time(lambda: straightforward_forward(robot, *next(it2)), number // 3)
    rows += [
        ("assisted_pkm: warm robot.forward (seed 0.01 away)", t_f, t_f0 / t_f, 0, "<= 20 us"),
        ("  baseline: straightforward Newton", t_f0, 1.0, 0, ""),
        ("  the same, CPU time: warm robot.forward", c_f, c_f0 / c_f, 0, "<= 20 us"),
        ("  the same, CPU time: straightforward Newton", c_f0, 1.0, 0, ""),
    ]

    def neutral(a, r=robot):
        q = pin.neutral(r.model)
        q[r.actuated_idx_q] = a
        return q

    t_c, fails = _cold(robot, rhos, neutral)
    rows.append(("assisted_pkm: forward from the neutral configuration (64)", t_c, float("nan"), fails, "0 failures"))
    fb = pkm.load("fivebar")
    pairs = _fivebar_pairs(50, rng)
    t_c, fails = _cold(fb, pairs)
    rows.append(("fivebar: forward from the neutral configuration (50)", t_c, float("nan"), fails, "0 failures"))
    tip = "tool"
    qf = [fb.forward(a) for a in pairs]
    itf = itertools.cycle(qf)
    rows.append(
        (
            "fivebar: robot.jacobian (world, xy)",
            median_time(lambda: fb.jacobian(next(itf), tip, "world"), number),
            float("nan"),
            0,
            "",
        )
    )
    wf = _warm_cases(fb, pairs, len(pairs), rng)
    itw = itertools.cycle(wf)
    rows.append(
        ("fivebar: warm robot.forward", median_time(lambda: fb.forward(*next(itw)), number), float("nan"), 0, "")
    )

    if ROBOTS.is_dir():
        for name in ("5bar_linkage", "robot_delta", "cassie_like", "digit_like_2legs_6D"):
            r = _load_community(name)
            n = len(r.actuated)
            cases = [np.zeros(n)] + [rng.uniform(-0.1, 0.1, n) for _ in range(9 if not args.quick else 2)]
            t_c, fails = _cold(r, cases)
            tag = f"{name} (nv {r.model.nv}, {n} motors)"
            rows.append((f"{tag}: forward from neutral ({len(cases)})", t_c, float("nan"), fails, "0 failures"))
            frame = "foot" if "digit" in name or "cassie" in name else "effector"
            qs_c = [r.forward(a) for a in cases]
            itc = itertools.cycle(qs_c)
            t_jc = median_time(
                lambda r=r, itc=itc, frame=frame: r.jacobian(next(itc), frame=frame, reference="world", rows="xyz"),
                number // 10,
            )
            rows.append((f"{tag}: robot.jacobian (world, xyz)", t_jc, float("nan"), 0, ""))
            warm_c = _warm_cases(r, cases, len(cases), rng)
            itw = itertools.cycle(warm_c)
            t_wc = median_time(lambda r=r, itw=itw: r.forward(*next(itw)), number // 10)
            rows.append((f"{tag}: warm robot.forward", t_wc, float("nan"), 0, ""))
    else:
        print(f"(community robots not found at {ROBOTS}: their rows are skipped)")

    print(f"machine: {machine()}")
    print(f"{'what':62s} {'median us':>10s} {'ratio':>7s} {'fails':>5s}  target")
    for name, t, ratio, fails, target in rows:
        rs = f"{ratio:6.2f}x" if ratio == ratio else "      -"
        print(f"{name:62s} {t * 1e6:10.1f} {rs} {fails:5d}  {target}")
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "machine": machine(),
                    "rows": [
                        {"name": n, "median_s": t, "ratio": r if r == r else None, "failures": f, "target": g}
                        for n, t, r, f, g in rows
                    ],
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
