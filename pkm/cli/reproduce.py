"""``pkm-kinematics reproduce``: recompute the paper into a folder."""

from __future__ import annotations

from pkm.cli.common import design_args, design_from

__all__ = ["register"]


def _cmd_reproduce(args) -> int:
    from pkm.reproduction.reproduce import FIGURES, reproduce

    rep = reproduce(args.out, design=design_from(args), progress=not args.quiet)
    bad = [c["quantity"] for c in rep["paper_checks"] if not c["agree"]]
    print(f"wrote {len(FIGURES)} figures, report.json and report.md to {args.out} in {rep['seconds']:.1f} s")
    print(f"paper checks: {len(rep['paper_checks']) - len(bad)}/{len(rep['paper_checks'])} agree"
          + ("" if not bad else "; disagree: " + "; ".join(bad)))
    return 0


def register(sub) -> None:
    """Add the subcommand(s) of this module to ``sub``."""
    r = sub.add_parser("reproduce", help="recompute the paper: figures, report.json, report.md")
    r.add_argument("--out", default="paper-results", metavar="DIR", help="output folder (default ./paper-results)")
    design_args(r)
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_reproduce)
