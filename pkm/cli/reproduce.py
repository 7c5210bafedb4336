"""``pkm-kinematics reproduce``: recompute the paper into a folder."""

from __future__ import annotations

import json

from pkm.cli.common import design_args, design_from

__all__ = ["register"]


def _cmd_reproduce(args) -> int:
    from pkm.reproduction.reproduce import FIGURES, reproduce

    rep = reproduce(args.out, design=design_from(args), progress=not (args.quiet or args.json), force=args.force)
    bad = [c["quantity"] for c in rep["paper_checks"] if not c["agree"]]
    n = len(rep["paper_checks"])
    if args.json:
        print(
            json.dumps(
                {
                    "out": str(args.out),
                    "files": [*FIGURES, "report.md", "report.json"],
                    "seconds": rep["seconds"],
                    "paper_checks_agree": n - len(bad),
                    "paper_checks": n,
                    "disagree": bad,
                }
            )
        )
        return 0
    print(f"wrote {len(FIGURES)} figures, report.json and report.md to {args.out} in {rep['seconds']:.1f} s")
    print(f"paper checks: {n - len(bad)}/{n} agree" + ("" if not bad else "; disagree: " + "; ".join(bad)))
    return 0


def register(sub) -> None:
    """Add the subcommand(s) of this module to ``sub``."""
    r = sub.add_parser(
        "reproduce",
        help="recompute the paper: figures, report.json, report.md",
        description="Recompute every number and figure of the paper (or of your design) into a "
        "folder, all or nothing. Example: pkm-kinematics reproduce --out results --quiet",
    )
    r.add_argument("--out", default="paper-results", metavar="DIR", help="output folder (default ./paper-results)")
    r.add_argument(
        "--force", action="store_true", help="replace files of the same name that pkm-kinematics did not write there"
    )
    design_args(r)
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--json", action="store_true", help="print one JSON object (errors too); implies --quiet")
    r.set_defaults(func=_cmd_reproduce)
