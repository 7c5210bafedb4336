"""``pkm-kinematics urdf`` and ``mjcf``: write a design's description files."""

from __future__ import annotations

import json

from pkm.cli.common import design_args, design_from

__all__ = ["register"]


def _cmd_urdf(args) -> int:
    from pkm.describe.export import export_urdf

    paths = export_urdf(design_from(args), args.out, force=args.force)
    if args.json:
        print(json.dumps({"files": [str(p) for p in paths]}))
    else:
        for p in paths:
            print(p)
    return 0


def _cmd_mjcf(args) -> int:
    from pkm.describe.export import export_mjcf

    path = export_mjcf(design_from(args), args.out, force=args.force)
    print(json.dumps({"files": [str(path)]}) if args.json else path)
    return 0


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
        help="write a design's URDF, closure sidecar and package.xml",
        description="Write a design's URDF, its closure sidecar and a ROS package.xml into a "
        "folder, all or nothing. Example: pkm-kinematics urdf --design symmetric --out desc",
    )
    design_args(u, presets=True)
    _out_args(u)
    u.set_defaults(func=_cmd_urdf)
    m = sub.add_parser(
        "mjcf",
        help="write a design's MJCF (closure as equality/connect)",
        description="Write a design's MJCF (the loop closure as an equality/connect constraint). "
        "Example: pkm-kinematics mjcf --gamma1 50 --out mj",
    )
    design_args(m, presets=True)
    _out_args(m)
    m.set_defaults(func=_cmd_mjcf)
