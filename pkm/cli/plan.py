"""``pkm-kinematics plan``: follow a tool path with the table relocating the workpiece.

Feeds at the command line are in mm/min (like G-code F); the API takes m/s.
"""

from __future__ import annotations

import json
import sys

from pkm.cli.common import design_args, design_from
from pkm.errors import PkmError

__all__ = ["DEFAULT_FEED_MM_MIN", "register"]

#: feed used when neither the G-code (F) nor --feed gives one, mm/min
DEFAULT_FEED_MM_MIN = 1200.0


def _mm_min(v: float, flag: str) -> float:
    """mm/min -> m/s, refusing non-positive or non-finite values."""
    import math

    if not (math.isfinite(v) and v > 0):
        raise PkmError(f"{flag} must be > 0 mm/min, got {v:g}")
    return v / 60000.0


def _three(v, flag: str, unit: str):
    if v is None:
        return None
    if len(v) not in (1, 3):
        raise PkmError(f"{flag} takes one value (every actuator) or three (rho1 rho2 rho3) in {unit}, got {len(v)}")
    return v * 3 if len(v) == 1 else v


_PAPER_ONLY = (
    "strategy",
    "rho3_start",
    "levels",
    "vmax",
    "gamma1",
    "theta1",
    "length",
    "rho1_limits",
    "rho2_limits",
    "rho3_limits",
)


def _read(args):
    """The path of the command line (its PkmWarnings as notes), F words dropped with --feed."""
    import warnings
    from dataclasses import replace

    from pkm.errors import PkmWarning
    from pkm.planning.path_file import read_path

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PkmWarning)
        path = read_path(args.path)
    notes = [str(w.message) for w in caught if issubclass(w.category, PkmWarning)]
    if args.feed is not None:
        path = type(path)(tuple(replace(s, feed_m_s=None) for s in path.segments))
    return path, notes


def _cmd_plan_robot(args) -> int:
    """``plan PATH --robot ROBOT``: any robot's task frame along the path (pkm.planning.robot_plan)."""
    from pkm.describe.bundled import load
    from pkm.planning.plan_output import clean_numbers
    from pkm.planning.robot_plan import plan_robot
    from pkm.planning.robot_plan_output import write_robot_plan

    paper = [
        "--" + d.replace("_", "-")
        for d in _PAPER_ONLY
        if getattr(args, d, None) is not None and not (d == "kappa_max" and args.kappa_max == 100.0)
    ]
    if paper:
        raise PkmError(
            f"{', '.join(paper)} apply to the paper's machine, not to --robot (a robot's joint "
            "velocity limits are its URDF's)"
        )
    if args.dt is not None and not args.dt > 0:
        raise PkmError(f"--dt must be > 0 s, got {args.dt:g}")
    feed = _mm_min(args.feed, "--feed") if args.feed is not None else DEFAULT_FEED_MM_MIN / 60000.0
    rapid = _mm_min(args.rapid, "--rapid") if args.rapid is not None else None
    robot = load(args.robot)
    path, notes = _read(args)
    p = plan_robot(
        robot,
        path,
        args.frame,
        args.reference,
        args.rows,
        origin=args.origin,
        feed_m_s=feed,
        rapid_m_s=rapid,
        dt=args.dt if args.dt is not None else 0.05,
        amax=args.amax,
    )
    files = write_robot_plan(p, args.out, force=args.force)
    m = p.summary
    if args.json:
        print(
            json.dumps(
                clean_numbers({"out": str(args.out), "files": [f.name for f in files], "plan": m, "notes": notes})
            )
        )
        return 0
    for msg in notes:
        print(f"note: {msg}")
    print(
        f"{m['robot']}: {m['frame']} in {m['reference']} (rows {m['rows']}), {m['duration_s']:.2f} s, "
        f"{m['samples']} samples, largest task error {m['path_error_max']:.2g}, max kappa {m['kappa_max']:.4f}"
    )
    for i, n in enumerate(m["joints"][: len(m["actuated"])]):
        print(
            f"  {n}: peak rate {m['peak_rate'][i]:.4g} (limit {m['vmax'][i]:g}), "
            f"peak acceleration {m['peak_acceleration'][i]:.4g} (limit {m['amax'][i]:g})"
        )
    print(f"wrote {len(files)} files to {args.out}")
    return 0


def _cmd_plan(args) -> int:
    from dataclasses import replace

    from pkm.errors import UnreachableError
    from pkm.planning.path_file import read_path
    from pkm.planning.plan_output import clean_numbers, write_plans
    from pkm.planning.planner import STRATEGIES, plan

    if not args.out.strip():
        raise PkmError(f"--out must name a folder, got {args.out!r}")
    if args.robot is not None:
        return _cmd_plan_robot(args)
    robot_only = [f"--{n}" for n in ("frame", "reference", "rows", "origin") if getattr(args, n) is not None]
    if robot_only:
        raise PkmError(f"{', '.join(robot_only)} apply with --robot only")
    if args.strategy is None:
        args.strategy = "optimal"
    names = STRATEGIES if args.strategy == "all" else (args.strategy,)
    if args.rho3_start is not None and "optimal" in names:
        raise PkmError(
            f"--rho3-start does not apply to --strategy {args.strategy} "
            "(the optimal strategy chooses the table's start)"
        )
    if args.levels is not None and "optimal" not in names:
        raise PkmError(f"--levels applies only to --strategy optimal, not {args.strategy}")
    if args.dt is not None and not args.dt > 0:
        raise PkmError(f"--dt must be > 0 s, got {args.dt:g}")
    design = design_from(args)
    feed = _mm_min(args.feed, "--feed") if args.feed is not None else DEFAULT_FEED_MM_MIN / 60000.0
    rapid = _mm_min(args.rapid, "--rapid") if args.rapid is not None else None
    vmax = _three(args.vmax, "--vmax", "m/s")
    amax = _three(args.amax, "--amax", "m/s^2")
    import warnings

    from pkm.errors import PkmWarning

    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PkmWarning)
        path = read_path(args.path)
    notes += [str(w.message) for w in caught if issubclass(w.category, PkmWarning)]
    if args.feed is not None:
        path = type(path)(tuple(replace(s, feed_m_s=None) for s in path.segments))
    progress = sys.stderr.isatty() and not args.json
    plans, failures = {}, {}
    for s in names:
        kw = {
            "feed_m_s": feed,
            "dt": args.dt if args.dt is not None else 0.05,
            "vmax": vmax,
            "amax": amax,
            "kappa_max": args.kappa_max,
            "rapid_m_s": rapid,
            "progress": progress,
        }
        if s != "optimal" and args.rho3_start is not None:
            kw["rho3_start"] = args.rho3_start
        if s == "optimal" and args.levels is not None:
            kw["levels"] = args.levels
        try:
            plans[s] = plan(design, path, s, **kw)
        except UnreachableError as exc:
            if len(names) == 1:
                raise
            failures[s] = exc
    if not plans:
        raise PkmError("no strategy can follow the path: " + "; ".join(str(e) for e in failures.values()))
    files = write_plans(
        plans, failures, args.out, design, path, animate=not args.no_animation, force=args.force, note=notes.append
    )
    if args.json:
        print(
            json.dumps(
                clean_numbers(
                    {
                        "out": str(args.out),
                        "files": [f.name for f in files],
                        "plans": {s: p.summary for s, p in plans.items()},
                        "failures": {s: str(e) for s, e in failures.items()},
                        "notes": notes,
                    }
                )
            )
        )
        return 0
    for msg in notes:
        print(f"note: {msg}")
    for s, p in plans.items():
        m = p.summary
        print(
            f"{s:10s} {m['duration_s']:.2f} s, max kappa_op {m['kappa_op_max']:.4f}, mean {m['kappa_op_mean']:.4f}, "
            f"table travel {m['table_travel_m']:.4f} m, peak speeds "
            + ", ".join(f"{v:.4f}" for v in m["peak_speed_m_s"])
            + " m/s, peak accelerations "
            + ", ".join(f"{v:.3f}" for v in m["peak_acceleration_m_s2"])
            + " m/s^2"
        )
        if "kappa_op_max_before_smoothing" in m:
            print(
                f"{'':10s} DP max kappa_op {m['kappa_op_max_before_smoothing']:.4f} before smoothing, "
                f"{m['kappa_op_max']:.4f} after"
            )
    for s, e in failures.items():
        print(f"{s:10s} cannot follow the path: {e}")
    print(f"wrote {len(files)} files to {args.out}")
    return 0


def register(sub) -> None:
    """Add the subcommand(s) of this module to ``sub``."""
    pl = sub.add_parser(
        "plan",
        help="follow a tool path on the workpiece with the table relocating it",
        description="Plan actuator trajectories that follow a tool path (G-code in mm or inch, or a .json/.yaml "
        "path description in m) on the table, within the actuators' velocity and acceleration limits. "
        "Feeds in mm/min. Example: pkm-kinematics plan part.nc --strategy all --feed 1200 --out plans",
    )
    pl.add_argument("path", metavar="PATH", help="G-code file, or a .json/.yaml path description (m)")
    pl.add_argument(
        "--robot",
        metavar="ROBOT",
        help="follow the path with this robot's task frame instead of the paper's machine: a bundled "
        "name or a URDF/MJCF path, as pkm.load takes it (closed-loop inverse kinematics, the URDF's "
        "joint velocity limits)",
    )
    pl.add_argument("--frame", help="with --robot: task frame (default the robot's)")
    pl.add_argument("--reference", help="with --robot: frame whose x-y plane holds the path (default the robot's)")
    pl.add_argument("--rows", help="with --robot: task rows, with x and y (default the robot's, e.g. xy or xyz)")
    pl.add_argument(
        "--origin",
        type=float,
        nargs="+",
        metavar="C",
        help="with --robot: task coordinates of the path's zero, in row order (m, rad; default those at home)",
    )
    pl.add_argument(
        "--strategy",
        choices=("fixed", "least_norm", "gradient", "optimal", "all"),
        help="how the table moves: fixed (stays at --rho3-start), least_norm (least-norm rates, eq. 7), "
        "gradient (null-space steering to lower kappa_op), optimal (DP minimising the worst "
        "kappa_op, then smoothed), all (compare them); default optimal",
    )
    pl.add_argument(
        "--feed",
        type=float,
        metavar="MM_PER_MIN",
        help=f"feed, mm/min (overrides every F; default F, or {DEFAULT_FEED_MM_MIN:g})",
    )
    pl.add_argument("--rapid", type=float, metavar="MM_PER_MIN", help="speed of G0 moves, mm/min (default 5 x feed)")
    pl.add_argument("--dt", type=float, metavar="S", help="sampling period, s (default 0.05)")
    pl.add_argument(
        "--vmax",
        type=float,
        nargs="+",
        metavar="V",
        help="actuator velocity limits, m/s: one value or three (default the URDF's: 2 2 1)",
    )
    pl.add_argument(
        "--amax",
        type=float,
        nargs="+",
        metavar="A",
        help="actuator acceleration limits, m/s^2: one value or three (default 1); with --robot one "
        "value or one per actuator, m/s^2 or rad/s^2",
    )
    pl.add_argument(
        "--rho3-start",
        type=float,
        metavar="M",
        help="table position, m, for fixed (default 0), least_norm and gradient "
        "(default the best-conditioned); not with optimal",
    )
    pl.add_argument("--levels", type=int, metavar="N", help="rho3 levels of the optimal DP (default 801)")
    pl.add_argument("--kappa-max", type=float, default=100.0, help="largest kappa_op allowed (default 100)")
    design_args(pl)
    pl.add_argument("--no-animation", action="store_true", help="skip the MeshCat animation pages")
    pl.add_argument("--json", action="store_true", help="print one JSON object (files, summaries, notes)")
    pl.add_argument("--out", required=True, metavar="DIR", help="output folder")
    pl.add_argument("--force", action="store_true", help="replace files of the same name in --out")
    pl.set_defaults(func=_cmd_plan)
