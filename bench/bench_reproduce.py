"""Benchmark: wall time of ``pkm-kinematics reproduce`` (target <= 20 s), median of 3 runs.

Run: python bench/bench_reproduce.py [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    times = []
    for _ in range(args.runs):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "pkm.cli.main", "reproduce", "--quiet", "--out", d], check=True,
                           stdout=subprocess.DEVNULL)
            times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    print(f"machine: {machine()}")
    print(f"pkm-kinematics reproduce (process start to exit): median {med:.2f} s over {args.runs} runs "
          f"(min {min(times):.2f}, max {max(times):.2f})")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "reproduce_s": times, "median_s": med}))


if __name__ == "__main__":
    main()
