"""Benchmark (issue 17): ``analyze(orthoglide_2dof, tool, world, xy, grid=100, refine=False)`` of this
tree against a baseline tree (an export of another commit), CPU time, interleaved.

Each round runs one child process per tree (PYTHONPATH at the tree: two ``pkm`` packages cannot live in one
process), each a warm-up and 3 timed runs (``time.process_time``); the medians are over all timed runs. It
asserts both trees give the same reached cells (SHA-1 of the occupancy mask), the same cell tests and the
same area and error (repr, to the last digit).

Run: python bench/bench_analysis_vs.py BASELINE_TREE [ROUNDS]
  (BASELINE_TREE e.g. from ``mkdir /tmp/base && git archive COMMIT pkm urdf | tar -x -C /tmp/base``)
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = """
import hashlib, json, sys, time
import numpy as np, pkm
from pkm.analysis import analyze
r = pkm.load("orthoglide_2dof")
def run():
    return analyze(r, "tool", "world", "xy", grid=100, refine=False)
run()
ts = []
for _ in range(int(sys.argv[1])):
    t = time.process_time(); a = run(); ts.append(time.process_time() - t)
o = a.occupancy
print(json.dumps({"t": ts, "result": [repr(a.workspace_area), repr(a.area_error),
      hashlib.sha1(np.ascontiguousarray(o.mask).tobytes()).hexdigest(), int(o.mask.sum()), o.ik_cells, o.ik_tried]}))
"""


def main() -> None:
    base = sys.argv[1]
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    roots = {"pkm": str(Path(__file__).resolve().parents[1]), "baseline": base}
    times: dict = {k: [] for k in roots}
    results: dict = {k: set() for k in roots}
    print("load before", Path("/proc/loadavg").read_text().strip())
    for _ in range(rounds):
        for k, root in roots.items():
            env = {**os.environ, "PYTHONPATH": root}
            out = subprocess.run(
                [sys.executable, "-c", CHILD, "3"], env=env, capture_output=True, text=True, check=True, cwd=root
            )
            o = json.loads(out.stdout)
            times[k] += o["t"]
            results[k].add(tuple(o["result"]))
    print("load after", Path("/proc/loadavg").read_text().strip())
    assert len(results["pkm"]) == 1 and results["pkm"] == results["baseline"], results
    print("identical (area, error, mask sha1, cells, ik cells, ik tests):", next(iter(results["pkm"])))
    m = {k: statistics.median(v) for k, v in times.items()}
    print(
        f"pkm {m['pkm']:.3f} s, baseline {m['baseline']:.3f} s, baseline / pkm {m['baseline'] / m['pkm']:.2f}x, "
        f"{len(times['pkm'])} runs each"
    )


if __name__ == "__main__":
    main()
