"""Benchmark of closed-loop inverse kinematics (issue 19) and seed-less forward kinematics (issue 17).

Rows (medians of repeated runs, interleaved in one process, in wall time and in CPU time
of the process; the ratio is to the warm ``robot.forward`` of the same robot, seed 0.01
away in every passive coordinate):

- warm ``robot.inverse`` (seed: the closed configuration of a target 1 mm away) of the
  bundled five-bar and of the Delta of tests/parallel_fixtures.py [target <= 2x the warm forward],
  and of the biglide of examples/ (the five-bar's two-motor path);
- cold ``robot.inverse`` from ``robot.home`` (targets 2-8 cm from home's);
- ``robot.forward`` without a seed (home's assembly mode: continuation from home).

Run: python bench/bench_inverse.py [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))
from common import cpu_time, machine, median_time  # noqa: E402

import pkm  # noqa: E402
from pkm.errors import PkmWarning  # noqa: E402


def _cycle(items):
    while True:
        yield from items


def _rows(name, robot, rng, number):
    home = robot.home
    x0 = robot.task_coordinates(home)
    targets = [x0 + rng.uniform(-0.03, 0.03, x0.size) for _ in range(32)]
    qs = [robot.inverse(x) for x in targets]
    warm_ik = [(x + 1e-3 * rng.choice([-1.0, 1.0], x.size), q) for x, q in zip(targets, qs, strict=True)]
    warm_fk = []
    for q in qs:
        v = np.zeros(robot.model.nv)
        v[robot.passive_idx_v] = 0.01 * rng.choice([-1.0, 1.0], robot.passive_idx_v.size)
        warm_fk.append((robot.actuated_values(q), pin.integrate(robot.model, q, v)))
    seedless = [robot.actuated_values(q) for q in qs]
    it_ik, it_fk, it_cold, it_free = _cycle(warm_ik), _cycle(warm_fk), _cycle(targets), _cycle(seedless)
    calls = {
        "fk": lambda: robot.forward(*next(it_fk)),
        "ik": lambda: (lambda x, s: robot.inverse(x, seed=s))(*next(it_ik)),
        "cold": lambda: robot.inverse(next(it_cold)),
        "free": lambda: robot.forward(next(it_free)),
    }
    wall: dict = {k: [] for k in calls}
    cpu: dict = {k: [] for k in calls}
    for _ in range(3):  # interleaved
        for k, fn in calls.items():
            wall[k].append(median_time(fn, number))
            cpu[k].append(cpu_time(fn, number))
    w = {k: float(np.median(v)) for k, v in wall.items()}
    c = {k: float(np.median(v)) for k, v in cpu.items()}
    labels = {
        "fk": ("warm robot.forward (the reference)", ""),
        "ik": ("warm robot.inverse", "<= 2x"),
        "cold": ("robot.inverse from home", ""),
        "free": ("robot.forward without seed", ""),
    }
    return [(f"{name}: {labels[k][0]}", w[k], w[k] / w["fk"], c[k], c[k] / c["fk"], labels[k][1]) for k in calls]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the rows as JSON")
    ap.add_argument("--number", type=int, default=200, help="calls per timed run")
    args = ap.parse_args()
    from tests.parallel_fixtures import delta_robot

    rng = np.random.default_rng(5)
    rows = _rows("fivebar", pkm.load("fivebar"), rng, args.number)
    with tempfile.TemporaryDirectory() as d, warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        rows += _rows("delta", delta_robot(d), rng, args.number)
    rows += _rows("biglide", pkm.load(ROOT / "examples" / "biglide.urdf"), rng, args.number)  # after: same draws above
    print(f"machine: {machine()}")
    print(f"machine load (1/5/15 min): {Path('/proc/loadavg').read_text().split()[:3]}")
    print(f"{'what':46s} {'wall us':>9s} {'ratio':>7s} {'CPU us':>9s} {'ratio':>7s}  target")
    for name, t, ratio, tc, rc, target in rows:
        print(f"{name:46s} {t * 1e6:9.1f} {ratio:6.2f}x {tc * 1e6:9.1f} {rc:6.2f}x  {target}")
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "machine": machine(),
                    "rows": [
                        {"name": n, "median_s": t, "ratio": r, "cpu_median_s": tc, "cpu_ratio": rc, "target": g}
                        for n, t, r, tc, rc, g in rows
                    ],
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
