"""Command-line interface: ``pkm-kinematics <command>``.

Angles are given and printed in degrees, lengths in m. Bad input prints one
line ``pkm-kinematics: error: ...`` on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from pkm.errors import PkmError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2
        self.exit(2, f"pkm-kinematics: error: {message}\n")


def _fmt(v: float, spec: str = ".4f") -> str:
    """Format a number, printing -0.0000 as 0.0000."""
    s = format(v, spec)
    return format(0.0, spec) if float(s) == 0 else s


def _design_args(p: argparse.ArgumentParser, presets: bool = False) -> None:
    """Design options (defaults: the paper's Orthoglide, or the ``--design`` preset)."""
    if presets:
        p.add_argument("--design", choices=("orthoglide", "symmetric"), default="orthoglide",
                       help="preset: orthoglide (gamma1 45 deg) or symmetric (case 3, gamma1 60 deg)")
    p.add_argument("--gamma1", type=float, metavar="DEG", help="half the angle between the slider axes, deg (default 45)")
    p.add_argument("--theta1", type=float, metavar="DEG", help="direction of the table axis from x0, deg (default 45)")
    p.add_argument("--length", type=float, metavar="M", help="link length L, m (default 1)")
    for i in (1, 2, 3):
        p.add_argument(f"--rho{i}-limits", type=float, nargs=2, metavar=("LO", "HI"),
                       help=f"limits of rho{i}, m (default the paper's)")
    if presets:
        p.add_argument("--no-table", action="store_true", help="the Orthoglide alone (fixed table)")


def _design_from(args):
    """The design the options describe: a preset (or the paper's) with the given overrides."""
    from pkm.paper.design import PRESETS, Design

    base = PRESETS[getattr(args, "design", "orthoglide")]
    lims = tuple(tuple(getattr(args, f"rho{i}_limits") or base.rho_limits[i - 1]) for i in (1, 2, 3))
    pick = lambda v, d: d if v is None else v  # noqa: E731
    return Design.from_degrees(pick(args.gamma1, base.gamma1_deg), pick(args.theta1, base.theta1_deg),
                               pick(args.length, base.length), lims, table=not getattr(args, "no_table", False))


def _cmd_jacobian(args) -> int:
    from pkm.reproduction.cases import case
    from pkm.reproduction.report_jacobian import jacobian_report

    if args.case is not None:
        c = case(args.case)
        design, rho = c.design, c.rho
    else:
        design, rho = _design_from(args), args.rho
    rep = jacobian_report(design, rho, args.method)
    if args.json:
        keys = ("J_op", "kappa_op", "kappa_o", "rho", "gamma_deg", "method", "c_world", "c_table", "q")
        print(json.dumps({k: rep[k] for k in keys if k in rep}, indent=2))
        return 0
    J = np.array(rep["J_op"])
    g1, g2, g3 = rep["gamma_deg"]
    print(f"method: {rep['method']}")
    print(f"design: gamma1 = {g1:.4f} deg, theta1 = {design.theta1_deg:.4f} deg, L = {design.length:g} m")
    print("rho = (" + ", ".join(_fmt(v) for v in rep["rho"]) + ") m")
    print(f"gamma2 = {g2:.4f} deg, gamma3 = {g3:.4f} deg")
    print("C = (" + ", ".join(_fmt(v) for v in rep["c_world"]) + ") m in world, ("
          + ", ".join(_fmt(v) for v in rep["c_table"]) + ") m on the table")
    if "q" in rep:
        print("q = [" + ", ".join(_fmt(v, ".6f") for v in rep["q"]) + "] (Pinocchio order)")
    print("J_op (table frame, m/s per m/s) =")
    for row in J:
        print("  [" + ", ".join(_fmt(v, "8.4f") for v in row) + "]")
    print(f"kappa_op = {rep['kappa_op']:.4f}")
    print(f"kappa_o  = {rep['kappa_o']:.4f}")
    return 0


def _cmd_urdf(args) -> int:
    from pkm.describe.export import export_urdf

    for p in export_urdf(_design_from(args), args.out):
        print(p)
    return 0


def _cmd_mjcf(args) -> int:
    from pkm.describe.export import export_mjcf

    print(export_mjcf(_design_from(args), args.out))
    return 0


def _read_path(path_arg: str):
    from pathlib import Path

    import yaml

    from pkm.planning.toolpath import from_description, parse_gcode

    p = Path(path_arg)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PkmError(f"cannot read tool path '{p}': {getattr(exc, 'strerror', None) or exc}") from None
    if p.suffix.lower() in (".json", ".yaml", ".yml"):
        try:
            return from_description(yaml.safe_load(text))
        except yaml.YAMLError as exc:
            raise PkmError(f"{p}: malformed path description: {str(exc).splitlines()[0]}") from None
    try:
        return parse_gcode(text)
    except PkmError as exc:
        raise PkmError(f"{p}: {exc}") from None


def _cmd_plan(args) -> int:
    from dataclasses import replace

    from pkm.planning.plan_output import write_plans
    from pkm.planning.planner import STRATEGIES, plan
    from pkm.errors import UnreachableError

    design = _design_from(args)
    path = _read_path(args.path)
    if args.feed is not None:
        if not args.feed > 0:
            raise PkmError(f"--feed must be > 0 mm/min, got {args.feed:g}")
        path = type(path)(tuple(replace(s, feed=None) for s in path.segments))
    feed = (args.feed or 1200.0) / 1000.0 / 60.0
    kw = dict(feed=feed, dt=args.dt, vmax=args.vmax, rho3_start=args.rho3_start, kappa_max=args.kappa_max)
    names = STRATEGIES if args.strategy == "all" else (args.strategy,)
    plans, failures = {}, {}
    for s in names:
        try:
            plans[s] = plan(design, path, s, **kw)
        except UnreachableError as exc:
            if len(names) == 1:
                raise
            failures[s] = exc
    files = write_plans(plans, failures, args.out, design, path, animate=not args.no_animation)
    for s, p in plans.items():
        m = p.summary
        print(f"{s:10s} max kappa_op {m['kappa_op_max']:.4f}, mean {m['kappa_op_mean']:.4f}, "
              f"table travel {m['table_travel_m']:.4f} m, peak speeds "
              + ", ".join(f"{v:.4f}" for v in m["peak_speed_m_s"]) + " m/s")
    for s, e in failures.items():
        print(f"{s:10s} cannot follow the path: {e}")
    print(f"wrote {len(files)} files to {args.out}")
    if not plans:
        raise PkmError("no strategy can follow the path")
    return 0


def _cmd_reproduce(args) -> int:
    from pkm.reproduction.reproduce import FIGURES, reproduce

    rep = reproduce(args.out, design=_design_from(args), progress=not args.quiet)
    bad = [c["quantity"] for c in rep["paper_checks"] if not c["agree"]]
    print(f"wrote {len(FIGURES)} figures, report.json and report.md to {args.out} in {rep['seconds']:.1f} s")
    print(f"paper checks: {len(rep['paper_checks']) - len(bad)}/{len(rep['paper_checks'])} agree"
          + ("" if not bad else "; disagree: " + "; ".join(bad)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    p = _Parser(prog="pkm-kinematics",
                description="Kinematic design of the 2-PRR Orthoglide with a translational table "
                            "(Moreno & Pamanes, 2011) on Pinocchio. Angles in deg, lengths in m.")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, required=True)
    j = sub.add_parser("jacobian", help="J_op, kappa_op and kappa_o at a configuration")
    src = j.add_mutually_exclusive_group(required=True)
    src.add_argument("--case", type=int, choices=(1, 2, 3), help="one of the paper's three cases")
    src.add_argument("--rho", type=float, nargs=3, metavar=("R1", "R2", "R3"), help="slider positions, m")
    _design_args(j)
    j.add_argument("--method", choices=("generic", "closed_form"), default="generic")
    j.add_argument("--json", action="store_true", help="print one JSON object")
    j.set_defaults(func=_cmd_jacobian)

    r = sub.add_parser("reproduce", help="recompute the paper: figures, report.json, report.md")
    r.add_argument("--out", default="paper-results", metavar="DIR", help="output folder (default ./paper-results)")
    _design_args(r)
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_reproduce)

    pl = sub.add_parser("plan", help="follow a tool path on the workpiece with the table relocating it")
    pl.add_argument("path", metavar="PATH", help="G-code file, or a .json/.yaml path description (m)")
    pl.add_argument("--strategy", choices=("fixed", "least_norm", "gradient", "optimal", "all"), default="optimal")
    pl.add_argument("--feed", type=float, metavar="MM_PER_MIN", help="feed rate, mm/min (overrides F; default F or 1200)")
    pl.add_argument("--dt", type=float, default=0.05, metavar="S", help="sampling period, s (default 0.05)")
    pl.add_argument("--vmax", type=float, nargs=3, metavar=("V1", "V2", "V3"), help="actuator speed limits, m/s (default the URDF's: 2 2 1)")
    pl.add_argument("--rho3-start", type=float, metavar="M", help="initial table position, m")
    pl.add_argument("--kappa-max", type=float, default=100.0, help="largest kappa_op allowed (default 100)")
    _design_args(pl)
    pl.add_argument("--no-animation", action="store_true", help="skip the MeshCat animation pages")
    pl.add_argument("--out", required=True, metavar="DIR", help="output folder")
    pl.set_defaults(func=_cmd_plan)

    u = sub.add_parser("urdf", help="write a design's URDF, closure sidecar and package.xml")
    _design_args(u, presets=True)
    u.add_argument("--out", required=True, metavar="DIR", help="output folder")
    u.set_defaults(func=_cmd_urdf)
    m = sub.add_parser("mjcf", help="write a design's MJCF (closure as equality/connect)")
    _design_args(m, presets=True)
    m.add_argument("--out", required=True, metavar="DIR", help="output folder")
    m.set_defaults(func=_cmd_mjcf)
    _plugins(sub)
    return p


def _plugins(sub) -> None:
    """Subcommands registered by other packages (entry points ``pkm_kinematics.commands``;
    ``viz`` registers ``view``). pkm itself imports no viewer."""
    from importlib.metadata import entry_points

    for ep in entry_points(group="pkm_kinematics.commands"):
        try:
            register = ep.load()
        except ImportError:
            continue
        register(sub)


def main(argv=None) -> int:
    """Entry point of ``pkm-kinematics``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except PkmError as exc:
        print(f"pkm-kinematics: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
