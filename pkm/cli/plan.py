"""``pkm-kinematics plan``: follow a tool path with the table relocating the workpiece."""

from __future__ import annotations

from pkm.cli.common import design_args, design_from
from pkm.errors import PkmError

__all__ = ["register"]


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

    design = design_from(args)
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


def register(sub) -> None:
    """Add the subcommand(s) of this module to ``sub``."""
    pl = sub.add_parser("plan", help="follow a tool path on the workpiece with the table relocating it")
    pl.add_argument("path", metavar="PATH", help="G-code file, or a .json/.yaml path description (m)")
    pl.add_argument("--strategy", choices=("fixed", "least_norm", "gradient", "optimal", "all"), default="optimal")
    pl.add_argument("--feed", type=float, metavar="MM_PER_MIN", help="feed rate, mm/min (overrides F; default F or 1200)")
    pl.add_argument("--dt", type=float, default=0.05, metavar="S", help="sampling period, s (default 0.05)")
    pl.add_argument("--vmax", type=float, nargs=3, metavar=("V1", "V2", "V3"), help="actuator speed limits, m/s (default the URDF's: 2 2 1)")
    pl.add_argument("--rho3-start", type=float, metavar="M", help="initial table position, m")
    pl.add_argument("--kappa-max", type=float, default=100.0, help="largest kappa_op allowed (default 100)")
    design_args(pl)
    pl.add_argument("--no-animation", action="store_true", help="skip the MeshCat animation pages")
    pl.add_argument("--out", required=True, metavar="DIR", help="output folder")
    pl.set_defaults(func=_cmd_plan)
