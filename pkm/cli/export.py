"""``pkm-kinematics urdf`` and ``mjcf``: write a design's, or any robot's, description files."""

from __future__ import annotations

import json

from pkm.cli.common import design_args, design_from, given
from pkm.errors import PkmError

__all__ = ["register"]

_DESIGN_FLAGS = ("design", "gamma1", "theta1", "length", "rho1_limits", "rho2_limits", "rho3_limits")


def _robot(args):
    """The robot named by ROBOT (design options refused with it), or None for a design."""
    if args.robot is None:
        return None
    flags = given(args, _DESIGN_FLAGS[1:]) + (["--design"] if args.design != "orthoglide" else [])
    flags += ["--no-table"] if args.no_table else []
    if flags:
        raise PkmError(
            f"{', '.join(flags)} describe the paper's machine; they do not apply to ROBOT {args.robot[:200]!r}"
        )
    from pkm.describe.bundled import load

    return load(args.robot)


def _cmd_urdf(args) -> int:
    from pkm.describe.export import export_robot_urdf, export_urdf

    robot = _robot(args)
    if robot is not None:
        paths = export_robot_urdf(robot, args.out, force=args.force)
    else:
        paths = export_urdf(design_from(args), args.out, force=args.force)
    if args.json:
        print(json.dumps({"files": [str(p) for p in paths]}))
    else:
        for p in paths:
            print(p)
    return 0


def _cmd_mjcf(args) -> int:
    from pkm.describe.export import export_mjcf, export_robot_mjcf

    robot = _robot(args)
    if robot is not None:
        path = export_robot_mjcf(robot, args.out, force=args.force)
    else:
        path = export_mjcf(design_from(args), args.out, force=args.force)
    print(json.dumps({"files": [str(path)]}) if args.json else path)
    return 0


def _robot_arg(p) -> None:
    p.add_argument(
        "robot",
        nargs="?",
        metavar="ROBOT",
        help="a robot to write: bundled name (fivebar, ...) or a URDF/MJCF path, as pkm.load takes it "
        "(default: the paper's machine of the design options)",
    )


def _out_args(p) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created when missing)")
    p.add_argument(
        "--force", action="store_true", help="replace files of the same name that pkm-kinematics did not write there"
    )
    p.add_argument("--json", action="store_true", help='print one JSON object {"files": [...]} (errors too)')


def register(sub) -> None:
    """Add the subcommand(s) of this module to ``sub``."""
    u = sub.add_parser(
        "urdf",
        help="write a design's (or any robot's) URDF, closure sidecar and package.xml",
        description="Write a design's URDF, its closure sidecar and a ROS package.xml into a "
        "folder, all or nothing; or any robot's URDF and sidecar (ROBOT; the sidecar states the robot's "
        "default task and home: effector, reference, rows, home). "
        "Example: pkm-kinematics urdf --design symmetric --out desc",
    )
    _robot_arg(u)
    design_args(u, presets=True)
    _out_args(u)
    u.set_defaults(func=_cmd_urdf)
    m = sub.add_parser(
        "mjcf",
        help="write a design's (or any robot's) MJCF, closures as equality constraints",
        description="Write a design's MJCF (the loop closure as an equality/connect constraint), or any "
        "robot's (ROBOT: every closure as equality/connect ('3d') or weld ('6d'), its actuators as "
        "position actuators). Example: pkm-kinematics mjcf examples/biglide.urdf --out mj",
    )
    _robot_arg(m)
    design_args(m, presets=True)
    _out_args(m)
    m.set_defaults(func=_cmd_mjcf)
