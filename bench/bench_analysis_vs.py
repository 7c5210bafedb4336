"""Benchmark (issues 17, 19): an analysis of this tree against a baseline tree (an export of another commit),
CPU time, interleaved, results asserted identical.

- ``--robot orthoglide`` (default): ``analyze(orthoglide_2dof, tool, world, xy, grid=100, refine=False)``, a
  warm-up and 3 timed runs per child;
- ``--robot delta``: the Delta of ``tests/parallel_fixtures.py`` (``delta_robot``: 3 motors within +-2 rad,
  9 passive coordinates), ``analyze(robot, platform, world, xyz, grid=30, refine=False)`` (27 000 samples),
  a warm-up and 1 timed run per child. Besides the baseline tree, this tree is also run with its certified
  early stops switched off (``pkm.core.inverse._CERTIFY = False``, variant ``pkm-full-iterations``).

Each round runs one child process per tree or variant (PYTHONPATH at the tree: two ``pkm`` packages cannot
live in one process; the fixtures' ``tests`` package comes from this tree), in turn. The medians are over all
timed runs. It asserts every tree and variant gives the same analysis: a SHA-1 over every field of the result
(arrays by their bytes, floats by repr; the stage timings left out), so bit for bit; it prints the figures a
user reads (area or volume and its error, the kappa statistics, the sample classes, the cell tests). The
compiled lane (``pkm/core/_native*.so``, not in git) must be built in each tree for a fair comparison.

Run: python bench/bench_analysis_vs.py BASELINE_TREE [ROUNDS] [--robot orthoglide|delta]
  (BASELINE_TREE e.g. from ``mkdir /tmp/base && git archive COMMIT pkm urdf | tar -x -C /tmp/base``, then the
  gcc command of docs/community.md, with its source hash, run in /tmp/base)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

CHILD = """
import dataclasses, hashlib, json, math, sys, tempfile, time
from pathlib import Path
import numpy as np
sys.path.append(sys.argv[3])  # the fixtures' tests package (after the tree's pkm)
import pkm
from pkm.analysis import analyze
if sys.argv[4] == "full":
    import pkm.core.inverse as inv
    inv._CERTIFY = False
tmp = tempfile.mkdtemp()
if sys.argv[2] == "delta":
    from tests.parallel_fixtures import delta_robot
    r = delta_robot(Path(tmp))
    def run():
        return analyze(r, r.task.frame, r.task.reference, "xyz", grid=30, refine=False)
else:
    r = pkm.load("orthoglide_2dof")
    def run():
        return analyze(r, "tool", "world", "xy", grid=100, refine=False)

def feed(h, x, seen):
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        for f in dataclasses.fields(x):
            if f.name != "seconds":
                h.update(f.name.encode()); feed(h, getattr(x, f.name), seen)
    elif isinstance(x, dict):
        for k in sorted(x, key=repr):
            h.update(repr(k).encode()); feed(h, x[k], seen)
    elif isinstance(x, (list, tuple)):
        h.update(b"[%d" % len(x))
        for v in x:
            feed(h, v, seen)
    elif isinstance(x, np.ndarray):
        h.update(repr((x.shape, x.dtype.str)).encode()); h.update(np.ascontiguousarray(x).tobytes())
    elif isinstance(x, (float, int, str, bool, type(None), np.generic)):
        h.update(repr(x).encode())
    elif hasattr(x, "__dict__") and id(x) not in seen:
        seen.add(id(x)); feed(h, vars(x), seen)
    else:
        h.update(repr(x).encode())

run()
ts = []
for _ in range(int(sys.argv[1])):
    t = time.process_time(); a = run(); ts.append(time.process_time() - t)
h = hashlib.sha1(); feed(h, a, set())
o = a.occupancy
k = a.kappa[np.isfinite(a.kappa)]
measure = a.workspace_volume if sys.argv[2] == "delta" else a.workspace_area
error = a.volume_error if sys.argv[2] == "delta" else a.area_error
print(json.dumps({"t": ts, "stages": a.seconds, "result": [h.hexdigest(), repr(measure), repr(error),
      int(o.mask.sum()), o.ik_cells, o.ik_tried, int(k.size), repr(float(k.min())), repr(float(np.median(k))),
      repr(float(k.max()))]}))
"""

FIELDS = "sha1, measure (m^2 or m^3), error, cells, ik cells reached, ik tests, kappas, kappa min, median, max"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline", help="the baseline tree (pkm/ and urdf/ of another commit)")
    ap.add_argument("rounds", nargs="?", type=int, default=3)
    ap.add_argument("--robot", choices=("orthoglide", "delta"), default="orthoglide")
    args = ap.parse_args()
    runs = "1" if args.robot == "delta" else "3"
    variants = {"pkm": (str(HERE), "-"), "baseline": (args.baseline, "-")}
    if args.robot == "delta":
        variants["pkm-full-iterations"] = (str(HERE), "full")
    times: dict = {k: [] for k in variants}
    stages: dict = {k: [] for k in variants}
    results: dict = {k: set() for k in variants}
    print("load before", Path("/proc/loadavg").read_text().strip())
    for _ in range(args.rounds):
        for k, (root, flag) in variants.items():
            env = {**os.environ, "PYTHONPATH": root}
            out = subprocess.run(
                [sys.executable, "-c", CHILD, runs, args.robot, str(HERE), flag],
                env=env,
                capture_output=True,
                text=True,
                check=True,
                cwd=root,
            )
            o = json.loads(out.stdout)
            times[k] += o["t"]
            stages[k].append(o["stages"])
            results[k].add(tuple(o["result"]))
    print("load after", Path("/proc/loadavg").read_text().strip())
    first = results["pkm"]
    assert len(first) == 1 and all(r == first for r in results.values()), results
    print(f"identical ({FIELDS}):", next(iter(first)))
    m = {k: statistics.median(v) for k, v in times.items()}
    for k in variants:
        st = {s: round(statistics.median(d[s] for d in stages[k]), 2) for s in stages[k][0]}
        print(
            f"{k}: {m[k]:.3f} s CPU (median of {len(times[k])}; runs {[round(t, 2) for t in times[k]]}), "
            f"{k} / pkm {m[k] / m['pkm']:.2f}x; stages (wall, medians) {st}"
        )


if __name__ == "__main__":
    main()
