"""Machining a part longer than the PKM's reach: the table relocates the workpiece.

Reads examples/part.nc (CAM G-code, mm) or any path given on the command line (G-code, or a
.yaml/.json path description in m), plans it with every strategy on the paper's Orthoglide +
table, and prints how each one does. ``fixed`` (the table never moves) cannot follow a part
that is longer than the Orthoglide's workspace W_o; the others can.

Run from the checkout: ``python examples/plan_part.py [PATH] [--dt S]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

import pkm
from pkm.planning.planner import plan_all
from pkm.planning.toolpath import from_description, parse_gcode

HERE = Path(__file__).resolve().parent


def read_path(path: Path):
    """A ToolPath from G-code (mm) or a YAML/JSON description (m)."""
    text = path.read_text(encoding="utf-8")
    if path.suffix.lower() in (".yaml", ".yml", ".json"):
        return from_description(yaml.safe_load(text))
    return parse_gcode(text)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path", nargs="?", default=str(HERE / "part.nc"), help="G-code or path description")
    ap.add_argument("--dt", type=float, default=0.1, help="sampling period, s")
    args = ap.parse_args(argv)
    path = read_path(Path(args.path))
    print(f"{args.path}: {len(path.segments)} segments, {path.length:.3f} m")
    results = plan_all(pkm.Design(), path, feed_m_s=0.05, dt=args.dt)
    for name, p in results.items():
        if isinstance(p, Exception):
            print(f"{name:10s} cannot follow the path: {p}")
        else:
            s = p.summary
            print(
                f"{name:10s} max kappa_op {s['kappa_op_max']:.4f}, table travel {s['table_travel_m']:.3f} m, "
                f"{p.t[-1]:.1f} s"
            )


if __name__ == "__main__":
    main()
