"""``pkm-kinematics analyze``: workspace, conditioning and singularities of any closed-loop robot."""

from __future__ import annotations

import json

from pkm.cli.common import load_robot, robot_args
from pkm.errors import PkmError

__all__ = ["register"]

_EXAMPLE = "Example: pkm-kinematics analyze orthoglide_2dof --frame tool --grid 80 --out results"


def _bounds(items) -> dict | None:
    if not items:
        return None
    out = {}
    for name, lo, hi in items:
        try:
            lo_f, hi_f = float(lo), float(hi)
        except ValueError:
            raise PkmError(
                f"--bounds {str(name)[:40]}: LO and HI must be numbers, got {str(lo)[:20]!r} {str(hi)[:20]!r}"
            ) from None
        if name in out:
            raise PkmError(f"--bounds given twice for joint '{str(name)[:40]}'")
        out[name] = (lo_f, hi_f)
    return out


def _cmd_analyze(args) -> int:
    from pkm.analysis.figures import FIGURES, write_figures
    from pkm.analysis.pipeline import analyze
    from pkm.analysis.report import analysis_document, summary_lines
    from pkm.util.staging import staged_output

    if args.grid < 2:
        raise PkmError(f"--grid must be at least 2 samples per actuated joint, got {args.grid}")
    robot = load_robot(args)
    a = analyze(
        robot,
        args.frame,
        reference=args.reference,
        rows=args.rows,
        grid=args.grid,
        progress=not (args.quiet or args.json),
        bounds=_bounds(args.bounds),
        length=args.length,
    )
    doc = analysis_document(a, robot)
    with staged_output(args.out, [*FIGURES, "analysis.json"], force=args.force) as stage:
        write_figures(a, robot, stage)
        (stage / "analysis.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    if args.json:
        print(json.dumps({**doc, "out": str(args.out)}, allow_nan=False))
    else:
        for line in summary_lines(doc):
            print(line)
        print(f"wrote analysis.json and {len(FIGURES)} figures to {args.out}")
    return 0


def register(sub) -> None:
    """Add the ``analyze`` subcommand to ``sub``."""
    r = sub.add_parser(
        "analyze",
        help="workspace, kappa map, singularities and best configuration of a robot",
        description="Sample the actuated space of a closed-loop robot on a grid, solve the forward "
        "kinematics by continuation, and write analysis.json (workspace area in m^2, "
        "kappa, GCI, classified singularities) and figures. Actuated values in m or rad. " + _EXAMPLE,
    )
    r.add_argument(
        "robot",
        metavar="ROBOT",
        help="bundled robot name (orthoglide_2dof, assisted_pkm, fivebar) or a URDF/MJCF path, as pkm.load takes it",
    )
    robot_args(r)
    r.add_argument(
        "--frame",
        help="task frame whose position and velocity are analysed (default the robot's own task, robot.task: "
        "its frame, reference and rows, e.g. the sidecar's effector:/reference:)",
    )
    r.add_argument(
        "--reference",
        help="frame the task is measured in (default world with --frame, else the robot's task reference)",
    )
    r.add_argument(
        "--rows",
        metavar="ROWS",
        help="task rows: any ordered subset of x y z rx ry rz, comma separated (e.g. x,y,rz), or the "
        "aliases xy, xyz, full (default xy with --frame, else the robot's task rows); the workspace is "
        "measured on the translational rows (two: area in m^2, three: volume in m^3)",
    )
    r.add_argument(
        "--length",
        type=float,
        default=None,
        metavar="L",
        help="characteristic length in m scaling the rotational rows in kappa (mixed rows are "
        "dimensionally inhomogeneous); stated in the report",
    )
    r.add_argument(
        "--grid",
        type=int,
        default=60,
        metavar="N",
        help="samples per actuated joint (default 60; N^k forward solves for k actuators)",
    )
    r.add_argument(
        "--bounds",
        nargs=3,
        action="append",
        metavar=("JOINT", "LO", "HI"),
        help="sampling bounds of an actuated joint (m or rad), required for joints without "
        "limits; repeat for several joints",
    )
    r.add_argument(
        "--out", default="analysis-results", metavar="DIR", help="output folder (default ./analysis-results)"
    )
    r.add_argument("--force", action="store_true", help="replace files of the same name in --out")
    r.add_argument(
        "--json", action="store_true", help="print the analysis.json document on stdout instead of the summary"
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_analyze)
