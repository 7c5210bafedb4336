"""Benchmark: pkm.analysis through the generic path, against the closed-form batch path, one process.

- ``analyze(orthoglide_2dof, frame tool, grid 100 x 100)`` [<= 1 s]: continuation forward
  kinematics, task Jacobians and kappa, singularity classification, both areas and the GCI
  (``refine=False``; the scipy refinement is timed on its own). Baseline: the closed-form batch
  path of the same grid (``pkm.paper.batch.forward_points``: analytic circle intersection,
  J_op, kappa), which knows the machine.
- ``analyze`` of a planar 3-RRR (rows xy, 3 actuators, grid 30^3 = 27 000 samples, +-0.12 rad
  about home) and of a Delta (rows xyz, grid 30^3, +-0.4 rad about home), the robots of
  tests/analysis_fixtures.py [<= 20 s each on 2 cores]; one run each (they are long), with the load.
- One leg of a community biped (``../shared/robots/cassie_like``, 5 motors, frame ``foot``,
  rows xyz, 3 samples per motor within +-0.1 rad), when it loads.

Run: python bench/bench_analysis.py [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine  # noqa: E402

import pkm  # noqa: E402
from pkm.analysis import analyze  # noqa: E402
from pkm.analysis.conditioning import refine_best  # noqa: E402
from pkm.core.task import Task  # noqa: E402
from pkm.paper.batch import forward_points  # noqa: E402
from pkm.paper.design import PRESETS  # noqa: E402

ROBOTS = Path(__file__).resolve().parents[1].parent / "shared" / "robots"


def _median(fn, repeat: int) -> float:
    fn()  # warm-up (imports, buffers)
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def _fixture_robots(rows: dict) -> None:
    """The 3-RRR and the Delta of tests/analysis_fixtures.py at grid 30 (27 000 samples each), one run."""
    import os
    import tempfile

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.analysis_fixtures import Delta, ThreeRRR, load

    with tempfile.TemporaryDirectory() as tmp:
        T = ThreeRRR()
        r = load(Path(tmp), T.name, *T.urdf())
        th0 = T.legs(0.0, 0.0, 0.0)[0]
        b = {f"a{i + 1}": (float(th0[i] - 0.12), float(th0[i] + 0.12)) for i in range(3)}
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        a = analyze(r, "tool", rows="xy", grid=30, bounds=b, seed=T.configuration(r, 0, 0, 0), refine=False)
        t = time.perf_counter() - t0
        rows["three_rrr_30^3_s"] = t
        rows["three_rrr_stages_s"] = {k: round(v, 3) for k, v in a.seconds.items()}
        print(
            f"3-RRR, rows xy, 30^3 = 27000 samples: {t:.2f} s (load {load0:.1f}); area {a.workspace_area:.6g} "
            f"+- {a.area_error:.2g} m^2; stages {rows['three_rrr_stages_s']}"
        )
        D = Delta()
        r = load(Path(tmp), D.name, *D.urdf())
        _, th0 = D.home()
        b = {f"m{i + 1}": (float(th0[i] - 0.4), float(th0[i] + 0.4)) for i in range(3)}
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        a = analyze(r, "tip_1", rows="xyz", grid=30, bounds=b, seed=D.seed(r), refine=False)
        t = time.perf_counter() - t0
        rows["delta_30^3_s"] = t
        rows["delta_stages_s"] = {k: round(v, 3) for k, v in a.seconds.items()}
        print(
            f"Delta, rows xyz, 30^3 = 27000 samples: {t:.2f} s (load {load0:.1f}); volume "
            f"{a.workspace_volume:.6g} +- {a.volume_error:.2g} m^3; stages {rows['delta_stages_s']}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE", help="write the figures to FILE")
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (median)")
    args = ap.parse_args()
    rows = {}
    robot = pkm.load("orthoglide_2dof")
    res = {}

    def generic():
        res["a"] = analyze(robot, "tool", "world", "xy", grid=100, refine=False)

    t_gen = _median(generic, args.repeat)
    a = res["a"]
    design = PRESETS["orthoglide"]
    rho = a.grid.values()
    t_cf = _median(lambda: forward_points(design, rho), args.repeat)
    stages = {k: round(v, 4) for k, v in a.seconds.items()}
    rows["analyze_100x100_s"] = t_gen
    rows["closed_form_batch_100x100_s"] = t_cf
    rows["ratio_generic_to_closed_form"] = t_gen / t_cf
    rows["stages_s"] = stages
    rows["per_sample_us"] = t_gen / rho.shape[0] * 1e6
    kb = int(np.argmin(np.where(np.isfinite(a.kappa), a.kappa, np.inf)))
    t_ref = _median(lambda: refine_best(robot, a.samples.q[kb], a.grid.lower, a.grid.upper, Task("tool")), args.repeat)
    rows["refine_best_s"] = t_ref
    print(f"machine: {machine()}")
    print(f"analyze 100x100 (generic): {t_gen:.3f} s ({rows['per_sample_us']:.0f} us/sample; stages {stages})")
    print(f"closed-form batch, same grid: {t_cf * 1e3:.2f} ms; generic / closed form = {t_gen / t_cf:.0f}x")
    print(f"refine_best (scipy Nelder-Mead): {t_ref * 1e3:.1f} ms")

    _fixture_robots(rows)
    leg = ROBOTS / "cassie_like" / "robot.urdf"
    if leg.is_file():
        try:
            with warnings.catch_warnings():  # the idle motions are reported as warnings
                warnings.simplefilter("ignore")
                r = pkm.load(leg, closures=leg.parent / "robot.yaml", package_dirs=[str(leg.parent)])
            if not r.constraint_models:
                raise pkm.PkmError("loaded without its closures (robot.yaml not found by this core)")
            bounds = {n: (-0.1, 0.1) for n in r.actuated}
            out = {}

            def run_leg():
                out["a"] = analyze(r, "foot", "world", "xyz", grid=3, bounds=bounds, refine=False)

            t_leg = _median(run_leg, max(1, args.repeat // 2))
            c = out["a"].samples.counts()
            rows["cassie_leg_3^5_s"] = t_leg
            rows["cassie_leg_counts"] = c
            print(f"cassie_like leg, 3^5 = 243 samples: {t_leg:.3f} s, {c}")
        except (pkm.PkmError, ValueError) as exc:
            rows["cassie_leg_error"] = str(exc)[:200]
            print(f"cassie_like leg: not analysed with this core: {str(exc)[:200]}")
    else:
        print(f"(community robots not found at {ROBOTS}: the biped leg row is skipped)")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
