"""``pkm-kinematics urdf`` and ``mjcf``: write a design's description files."""

from __future__ import annotations

from pkm.cli.common import design_args, design_from

__all__ = ["register"]


def _cmd_urdf(args) -> int:
    from pkm.describe.export import export_urdf

    for p in export_urdf(design_from(args), args.out):
        print(p)
    return 0


def _cmd_mjcf(args) -> int:
    from pkm.describe.export import export_mjcf

    print(export_mjcf(design_from(args), args.out))
    return 0


def register(sub) -> None:
    """Add the subcommand(s) of this module to ``sub``."""
    u = sub.add_parser("urdf", help="write a design's URDF, closure sidecar and package.xml")
    design_args(u, presets=True)
    u.add_argument("--out", required=True, metavar="DIR", help="output folder")
    u.set_defaults(func=_cmd_urdf)
    m = sub.add_parser("mjcf", help="write a design's MJCF (closure as equality/connect)")
    design_args(m, presets=True)
    m.add_argument("--out", required=True, metavar="DIR", help="output folder")
    m.set_defaults(func=_cmd_mjcf)
