"""Benchmark: the machining planner, per strategy, against the cheapest plan of the same path (one process).

Paths: the Fanuc contour of ``tests/data/cam/fanuc_contour.nc`` (1.14 m, lines and
arcs, 20 mm/s) and a 2 m line along the table axis (50 mm/s). For each strategy:
median wall time of :func:`pkm.planning.planner.plan` (dt = 0.05 s, limits 2/2/1 m/s,
1 m/s^2), its ratio to ``fixed`` (the table held still: IK + feed profile +
sampling + limit check only; on the line, where ``fixed`` cannot follow the path,
to ``least_norm``), and the plan's duration.

Run: python bench/bench_planner.py [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine, median_time  # noqa: E402

import pkm  # noqa: E402
from pkm.errors import PkmWarning  # noqa: E402
from pkm.planning.planner import STRATEGIES, plan  # noqa: E402
from pkm.planning.toolpath import from_description, parse_gcode  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE", help="write the table as JSON")
    ap.add_argument("--repeat", type=int, default=3, help="runs per median (default 3)")
    args = ap.parse_args(argv)
    D = pkm.Design()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        contour = parse_gcode((ROOT / "tests" / "data" / "cam" / "fanuc_contour.nc").read_text())
    cases = {
        "fanuc contour": (contour, 0.02, "fixed"),
        "2 m line": (from_description({"polyline": [[0.0, -1.4], [0.0, 0.6]]}), 0.05, "least_norm"),
    }
    rows = []
    print(machine())
    for name, (path, feed, base) in cases.items():
        times = {}
        for s in STRATEGIES:
            try:
                p = plan(D, path, s, feed_m_s=feed)
            except pkm.UnreachableError:
                continue
            times[s] = (
                median_time(lambda s=s, path=path, feed=feed: plan(D, path, s, feed_m_s=feed), 1, args.repeat),
                p,
            )
        for s, (t, p) in times.items():
            ratio = t / times[base][0]
            rows.append(
                {
                    "path": name,
                    "strategy": s,
                    "median_s": t,
                    "ratio_to_" + base: ratio,
                    "samples": p.summary["samples"],
                    "duration_s": p.summary["duration_s"],
                }
            )
            print(
                f"{name:14s} {s:10s} {t:7.3f} s  {ratio:5.2f}x {base:10s} {p.summary['samples']:6d} samples, "
                f"plan {p.summary['duration_s']:.2f} s (nominal {p.summary['nominal_duration_s']:.2f} s)"
            )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
