"""Benchmark: wall time of ``pkm-kinematics reproduce`` (process start to exit) against the previous version.

The baseline is the previous implementation, kept here: the scalar golden-section
search of ``isotropic_continuum`` (13,612 one-point calls of the closed form) and
figures saved with ``bbox_inches="tight"`` (a second layout pass per figure), drawn one
after the other in the process (no worker processes). It runs as the same command with
those three pieces patched back in. Runs alternate
(current, baseline, current, ...) so both see the same machine load; medians and
their ratio are printed. Also times the search alone on the 401 x 401 map.

Run: python bench/bench_reproduce.py [--runs N] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine, median_time  # noqa: E402

TARGET_S = 3.0


# -- the previous implementation (baseline) -----------------------------------------------
def _golden_min(f, a: float, b: float, iters: int = 80) -> float:
    g = (math.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return 0.5 * (a + b)


def old_isotropic_continuum(kmap, tol: float = 1e-9, coarse: float = 0.05):
    """The previous ``isotropic_continuum``: one scalar golden-section search per map column."""
    from pkm.paper.batch import evaluate_points
    from pkm.reproduction.condition import IsotropicSegment

    d = kmap.design
    k = np.where(kmap.inside, kmap.kappa_o, np.inf)
    dy = float(kmap.y[1] - kmap.y[0])
    pts = []
    for j, x in enumerate(kmap.x):
        i = int(np.argmin(k[:, j]))
        if not k[i, j] <= 1.0 + coarse:
            continue

        def f(y, x=x):
            v = evaluate_points(d, np.array([x, y]))
            return float(v["kappa_o"]) if bool(v["inside"]) else np.inf

        y = _golden_min(f, float(kmap.y[i]) - dy, float(kmap.y[i]) + dy)
        if f(y) <= 1.0 + tol:
            pts.append((float(x), y))
    if len(pts) < 3:
        return None
    P = np.array(pts)
    c = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - c)
    u = vt[0]
    ang = math.degrees(math.atan2(u[1], u[0]))
    if ang <= -90:
        ang += 180
    elif ang > 90:
        ang -= 180
    t = (P - c) @ u
    off = np.abs((P - c) @ vt[1])
    ends = np.array([c + t.min() * u, c + t.max() * u])
    return IsotropicSegment(P, ang, ends, float(t.max() - t.min()), float(off.max()))


def old_save(fig, path):
    """The previous figure saving: a tight bounding box (a second layout pass)."""
    from pkm.reproduction import figures

    path = Path(path)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    figures._plt().close(fig)
    return path


def _run_baseline(out: str) -> int:
    """``pkm-kinematics reproduce --quiet --out OUT`` with the previous implementation patched in."""
    from pkm.cli.main import main
    from pkm.reproduction import drawer, figures, reproduce

    reproduce.isotropic_continuum = old_isotropic_continuum
    figures._save = old_save
    drawer.WORKERS = 0  # the figures drawn one after the other, in the process
    return main(["reproduce", "--quiet", "--out", out])


# -- timing -------------------------------------------------------------------------------
def _time_command(cmd: list[str]) -> tuple[float, float]:
    """Wall time (s) and CPU time (user + system, s) of one run of ``cmd OUT``."""
    with tempfile.TemporaryDirectory() as d:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([*cmd, d], check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def _search_times() -> tuple[float, float, bool, float]:
    from pkm import Design
    from pkm.reproduction.condition import condition_map, isotropic_continuum

    km = condition_map(Design(), 401)
    new, old = isotropic_continuum(km).points, old_isotropic_continuum(km).points
    same = bool(np.array_equal(new, old))
    diff = float(np.abs(new - old).max()) if new.shape == old.shape else float("inf")
    return (
        median_time(lambda: isotropic_continuum(km), 3, 5),
        median_time(lambda: old_isotropic_continuum(km), 1, 3),
        same,
        diff,
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE", help="also write the figures to FILE")
    ap.add_argument("--runs", type=int, default=5, help="runs of each version (default 5)")
    ap.add_argument("--baseline-run", metavar="OUT", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.baseline_run:
        return _run_baseline(args.baseline_run)
    current_cmd = [sys.executable, "-m", "pkm.cli", "reproduce", "--quiet", "--out"]
    baseline_cmd = [sys.executable, str(Path(__file__).resolve()), "--baseline-run"]
    _time_command(current_cmd)  # warm the file caches
    cur, base = [], []
    for _ in range(args.runs):
        cur.append(_time_command(current_cmd))
        base.append(_time_command(baseline_cmd))
    med = lambda runs, k: statistics.median(r[k] for r in runs)  # noqa: E731
    mc, mb, cc, cb = med(cur, 0), med(base, 0), med(cur, 1), med(base, 1)
    s_new, s_old, same, diff = _search_times()
    print(f"machine: {machine()}")
    print(f"pkm-kinematics reproduce (process start to exit), median of {args.runs} alternating runs:")
    print(
        f"  current   wall {mc:.2f} s (min {min(r[0] for r in cur):.2f}), CPU {cc:.2f} s   target <= {TARGET_S:.1f} s"
    )
    print(f"  previous  wall {mb:.2f} s (min {min(r[0] for r in base):.2f}), CPU {cb:.2f} s")
    print(f"  ratio previous / current: wall {mb / mc:.2f}x, CPU {cb / cc:.2f}x")
    print(
        f"isotropic_continuum on the 401 x 401 map: {s_new * 1e3:.1f} ms vectorised, {s_old * 1e3:.0f} ms scalar "
        f"({s_old / s_new:.0f}x), identical points: {same} (largest difference {diff:.2g} m)"
    )
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "machine": machine(),
                    "load_average": os.getloadavg()[0],
                    "current_wall_cpu_s": cur,
                    "previous_wall_cpu_s": base,
                    "current_median_wall_s": mc,
                    "previous_median_wall_s": mb,
                    "current_median_cpu_s": cc,
                    "previous_median_cpu_s": cb,
                    "ratio_wall": mb / mc,
                    "ratio_cpu": cb / cc,
                    "search_vectorised_s": s_new,
                    "search_scalar_s": s_old,
                    "search_identical_points": same,
                    "search_largest_point_difference_m": diff,
                }
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
