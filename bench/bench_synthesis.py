"""Synthesis on Dask: evaluations per second with 1 and 2 local workers, and the overhead per evaluation.

Run from the checkout: ``PYTHONPATH=$PWD .venv/bin/python bench/bench_synthesis.py``.

- five-bar (a xacro of its own, l1 and l2 searched): ``kappa_max`` over a disk (IK at the region's points,
  the worst point refined), about 0.2 s per design;
- Delta (tests/parallel_fixtures.py, arm l1 and forearm l2 searched): ``isotropy`` (an analysis on a 6^3
  actuated grid, refined), xyz rows;
- overhead: a no-op evaluation through the engine (2 workers) versus the same calls in this process.

Each robot evaluates the same designs with 1 and with 2 workers (cluster start-up not counted; one warm-up
batch first), interleaved over ``--repeat`` rounds; medians. The machine's load average is printed: it is
shared with other jobs, and a loaded machine lowers the 2-worker ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pkm.core.task import Task  # noqa: E402
from pkm.synthesis.engine import Engine  # noqa: E402
from pkm.synthesis.evaluate import Problem, evaluate_design  # noqa: E402
from pkm.synthesis.parametric import CallableRobot, Parameter, XacroRobot  # noqa: E402
from pkm.synthesis.region import parse_region  # noqa: E402

FIVEBAR = (ROOT / "tests" / "test_synthesis.py").read_text().split('FIVEBAR = """')[1].split('"""')[0]
SIDECAR = "closed_loop: [[tool, tip_2]]\ntype: [3d]\nname_mot: [q1, q2]\neffector: tool\nhome: [2.0, 1.1]\n"


def build_delta(values):
    """The Delta of tests/parallel_fixtures.py with arm l1 and forearm l2 (m)."""
    from pkm.core.loader import load_urdf
    from tests.parallel_fixtures import Delta, delta_texts

    urdf, side = delta_texts(Delta(l1=values["l1"], l2=values["l2"]))
    return load_urdf(urdf, closures=side)


def noop(problem, x):
    """An evaluation that does nothing: what the engine costs per design."""
    return {"params": {"a": float(x[0])}, "status": "ok", "objectives": {"size": 0.0}}


def rate(engine, fn, problem, designs) -> float:
    engine.cache.clear()
    t0 = time.perf_counter()
    engine.map(fn, problem, designs)
    return len(designs) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=12, help="designs per batch (default 12)")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds (default 3)")
    args = ap.parse_args()
    os.environ["PYTHONPATH"] = str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")
    rng = np.random.default_rng(1)
    tmp = Path(tempfile.mkdtemp())
    (tmp / "fivebar.urdf.xacro").write_text(FIVEBAR)
    (tmp / "fivebar.closures.yaml").write_text(SIDECAR)
    fb = Problem(
        XacroRobot.from_file(tmp / "fivebar.urdf.xacro"),
        (Parameter("l1", 0.5, 0.8), Parameter("l2", 0.8, 1.2)),
        Task("tool"),
        ("kappa_max",),
        region=parse_region(["disk", "0", "0.9", "0.15"], 0.05),
    )
    delta = Problem(
        CallableRobot(build_delta, {"l1": 0.3, "l2": 0.6}),
        (Parameter("l1", 0.25, 0.35), Parameter("l2", 0.55, 0.7)),
        Task("platform", axes=("x", "y", "z")),
        ("isotropy",),
        grid=6,
    )
    cases = {
        "five-bar kappa_max": (fb, rng.uniform([0.5, 0.8], [0.8, 1.2], (args.designs, 2))),
        "Delta isotropy": (delta, rng.uniform([0.25, 0.55], [0.35, 0.7], (args.designs, 2))),
    }
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 cores, shared with other jobs)")
    with Engine(workers=0) as e0:
        for name, (p, X) in cases.items():
            t0 = time.perf_counter()
            recs = e0.map(evaluate_design, p, X.tolist()[:3])
            s = (time.perf_counter() - t0) / 3
            print(f"{name}: {s:.3f} s per evaluation in this process; statuses {[r['status'] for r in recs]}")
    res: dict = {n: {1: [], 2: []} for n in cases}
    engines = {n: Engine(workers=n) for n in (1, 2)}
    try:
        for n, e in engines.items():  # warm-up: workers import pkm and build a robot once
            for name, (p, X) in cases.items():
                recs = e.map(evaluate_design, p, X.tolist()[:2])
                print(f"warm-up, {n} worker(s), {name}: {[r['status'] for r in recs]}", flush=True)
        for _ in range(args.repeat):
            for name, (p, X) in cases.items():
                for n, e in engines.items():
                    res[name][n].append(rate(e, evaluate_design, p, X.tolist()))
        over = []
        prob = cases["five-bar kappa_max"][0]
        xs = [[float(i)] for i in range(400)]
        for _ in range(args.repeat):
            engines[2].cache.clear()
            t0 = time.perf_counter()
            engines[2].map(noop, prob, xs)
            dask_s = (time.perf_counter() - t0) / len(xs)
            t0 = time.perf_counter()
            for x in xs:
                noop(prob, x)
            over.append(dask_s - (time.perf_counter() - t0) / len(xs))
    finally:
        for e in engines.values():
            e.close()
    for name, r in res.items():
        one, two = statistics.median(r[1]), statistics.median(r[2])
        print(f"{name}: {one:.2f} designs/s with 1 worker, {two:.2f} with 2: {two / one:.2f}x")
    print(f"Dask overhead per evaluation (2 workers, 400 no-op designs): {1e3 * statistics.median(over):.2f} ms")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
