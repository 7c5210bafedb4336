"""Shared pieces of the command line: the one-line-error parser, number formatting and
the design options every subcommand takes (angles in deg, lengths in m)."""

from __future__ import annotations

import argparse

__all__ = ["Parser", "design_args", "design_from", "fmt"]



class Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2
        self.exit(2, f"pkm-kinematics: error: {message}\n")


def fmt(v: float, spec: str = ".4f") -> str:
    """Format a number, printing -0.0000 as 0.0000."""
    s = format(v, spec)
    return format(0.0, spec) if float(s) == 0 else s


def design_args(p: argparse.ArgumentParser, presets: bool = False) -> None:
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


def design_from(args):
    """The design the options describe: a preset (or the paper's) with the given overrides."""
    from pkm.paper.design import PRESETS, Design

    base = PRESETS[getattr(args, "design", "orthoglide")]
    lims = tuple(tuple(getattr(args, f"rho{i}_limits") or base.rho_limits[i - 1]) for i in (1, 2, 3))
    pick = lambda v, d: d if v is None else v  # noqa: E731
    return Design.from_degrees(pick(args.gamma1, base.gamma1_deg), pick(args.theta1, base.theta1_deg),
                               pick(args.length, base.length), lims, table=not getattr(args, "no_table", False))
