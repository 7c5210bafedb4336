"""Benchmark of closed-loop inverse kinematics, warm, against warm forward kinematics of the same robot.

Rows (medians of repeated runs, interleaved in one process; target: IK <= 2x forward):

- the bundled five-bar (``pkm.load("fivebar")``, task: tool x, y in world);
- the Delta of tests/parallel_fixtures.py (task: the platform's x, y, z in world).

"Warm": every call starts next to its answer, as a planner's next path point does. Forward:
``robot.forward(values, seed=q_near)`` with ``q_near`` the closed configuration moved 0.01 (rad or
m) in every passive coordinate; IK: ``robot.inverse(target, seed=q_prev)`` with ``q_prev`` the
closed configuration of a target 0.1 mm away (closed, as along a path). Each case is solved
once first and checked (closure residual and task error <= 1e-10).

Run: python bench/bench_ik.py [--json FILE] [--quick]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import cpu_time, machine  # noqa: E402

import pkm  # noqa: E402


def _robots(folder: Path):
    from tests import parallel_fixtures as pf

    return [("five-bar", pkm.load("fivebar"), 0.1), ("Delta", pf.delta_robot(folder / "delta"), 0.05)]


def _cases(robot, n: int, span: float, rng):
    """(values, warm forward seed, IK target, warm IK seed) around home."""
    home = robot.home
    task = robot.task
    t0 = robot.task_coordinates(home)
    out = []
    while len(out) < n:
        target = t0 + rng.uniform(-span, span, t0.size) * np.array([1.0 if a in "xyz" else 0.0 for a in task.axes])
        try:
            q = robot.inverse(target, seed=home)
            prev = robot.inverse(target + 1e-4, seed=q)
        except pkm.PkmError:
            continue
        near = q.copy()
        near[robot.passive_idx_v] += 0.01  # q and v coordinates coincide on these robots
        values = robot.actuated_values(q)
        assert np.linalg.norm(robot.constraint_residual(robot.forward(values, seed=near))) <= 1e-10
        qi = robot.inverse(target, seed=prev)
        assert np.abs(robot.task_coordinates(qi) - target).max() <= 1e-10
        assert np.abs(robot.constraint_residual(qi)).max() <= 1e-10
        out.append((values, near, target, prev))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--quick", action="store_true", help="fewer cases and repeats")
    args = ap.parse_args(argv)
    n, number, repeat = (5, 20, 3) if args.quick else (20, 50, 7)
    rng = np.random.default_rng(7)
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, robot, span in _robots(Path(tmp)):
            cases = _cases(robot, n, span, rng)
            it = {"k": 0}

            def fwd(cases=cases, robot=robot, it=it):
                v, near, _, _ = cases[it["k"] % len(cases)]
                it["k"] += 1
                robot.forward(v, seed=near)

            def ik(cases=cases, robot=robot, it=it):
                _, _, target, prev = cases[it["k"] % len(cases)]
                it["k"] += 1
                robot.inverse(target, seed=prev)

            f_runs, i_runs = [], []
            for _ in range(3):  # interleaved: the load of the machine hits both alike
                f_runs.append(cpu_time(fwd, number, repeat))
                i_runs.append(cpu_time(ik, number, repeat))
            f, i = float(np.median(f_runs)), float(np.median(i_runs))
            rows[name] = {"forward_warm_us": f * 1e6, "inverse_warm_us": i * 1e6, "ratio": i / f}
            print(f"{name:9s} warm forward {f * 1e6:8.1f} us   warm inverse {i * 1e6:8.1f} us   ratio {i / f:.2f}")
    print(machine())
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "time": time.time(), "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
