"""``pkm-kinematics jacobian``: J_op, kappa_op and kappa_o at a configuration."""

from __future__ import annotations

import json
import math

import numpy as np

from pkm.cli.common import LENGTH, design_args, design_from, fmt, given
from pkm.errors import PkmError

__all__ = ["register"]


def _cmd_jacobian(args) -> int:
    from pkm.reproduction.cases import case
    from pkm.reproduction.report_jacobian import jacobian_report

    if args.case is not None:
        extra = given(args)
        if extra:
            raise PkmError(
                f"{', '.join(extra)} cannot apply with --case (the case fixes the design); "
                "use --rho with the design options instead"
            )
        c = case(args.case)
        design, rho = c.design, c.rho
    else:
        design, rho = design_from(args), args.rho
    rep = jacobian_report(design, rho, args.method)
    if args.json:
        keys = ("J_op", "kappa_op", "kappa_o", "rho", "gamma_deg", "method", "c_world", "c_table", "q")
        print(json.dumps(_json_safe({k: rep[k] for k in keys if k in rep}), indent=2, allow_nan=False))
        return 0
    J = np.array(rep["J_op"])
    g1, g2, g3 = rep["gamma_deg"]
    print(f"method: {rep['method']}")
    print(f"design: gamma1 = {g1:.4f} deg, theta1 = {design.theta1_deg:.4f} deg, L = {design.length:g} m")
    print("rho = (" + ", ".join(fmt(v) for v in rep["rho"]) + ") m")
    print(f"gamma2 = {g2:.4f} deg, gamma3 = {g3:.4f} deg")
    print(
        "C = ("
        + ", ".join(fmt(v) for v in rep["c_world"])
        + ") m in world, ("
        + ", ".join(fmt(v) for v in rep["c_table"])
        + ") m on the table"
    )
    if "q" in rep:
        print("q = [" + ", ".join(fmt(v, ".6f") for v in rep["q"]) + "] (Pinocchio order)")
    print("J_op (table frame, m/s per m/s) =")
    for row in J:
        print("  [" + ", ".join(fmt(v, "8.4f") for v in row) + "]")
    print(f"kappa_op = {rep['kappa_op']:.4f}")
    print(f"kappa_o  = {rep['kappa_o']:.4f}")
    return 0


def _json_safe(x):
    """inf/nan (e.g. kappa_o = inf at a serial singularity) become null: strict JSON."""
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def register(sub) -> None:
    """Add the subcommand(s) of this module to ``sub``."""
    j = sub.add_parser(
        "jacobian",
        help="J_op, kappa_op and kappa_o at a configuration",
        description="J_op (table frame), kappa_op and kappa_o at one configuration: one of the "
        "paper's cases, or slider positions of a design. "
        "Example: pkm-kinematics jacobian --rho 0.7 0.9 -0.2 --gamma1 50 --json",
    )
    src = j.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--case",
        type=int,
        choices=(1, 2, 3),
        help="one of the paper's three cases (fixes the design: no design options with it)",
    )
    src.add_argument("--rho", type=LENGTH, nargs=3, metavar=("R1", "R2", "R3"), help="slider positions, m")
    design_args(j)
    j.add_argument(
        "--method",
        choices=("generic", "closed_form"),
        default="generic",
        help="generic: Pinocchio's closed-loop constraint Jacobians (default); closed_form: the paper's eq. (13)",
    )
    j.add_argument(
        "--json",
        action="store_true",
        help='print one JSON object (errors too: {"error": ..., "type": ...}); inf as null',
    )
    j.set_defaults(func=_cmd_jacobian)
