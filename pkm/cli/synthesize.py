"""``pkm-kinematics synthesize``: dimensional synthesis of a parametric robot on Dask."""

from __future__ import annotations

import json
import math

from pkm.errors import PkmError

__all__ = ["register"]

_EXAMPLE = "Example: pkm-kinematics synthesize paper --param gamma1 0.35 1.4 --objective isotropy --budget 40 --out syn"


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise PkmError(f"{what}: {str(text)[:40]!r} is not a number") from None
    if not math.isfinite(v):
        raise PkmError(f"{what}: {str(text)[:40]!r} is not finite")
    return v


def _pairs(items, what: str) -> dict:
    out: dict = {}
    for name, lo, hi in items or ():
        if name in out:
            raise PkmError(f"{what} given twice for '{str(name)[:40]}'")
        out[name] = (_number(lo, f"{what} {name} LO"), _number(hi, f"{what} {name} HI"))
    return out


def _cmd(args) -> int:
    from pkm.synthesis.region import parse_region
    from pkm.synthesis.run import synthesize

    params = [(n, lo, hi) for n, (lo, hi) in _pairs(args.param, "--param").items()]
    fixed = {}
    for name, value in args.set or ():
        fixed[name] = _number(value, f"--set {name}")
    region = parse_region(args.region, args.resolution) if args.region else None
    res = synthesize(
        args.robot,
        params,
        frame=args.frame,
        reference=args.reference,
        rows=args.rows,
        objectives=args.objective or ["isotropy"],
        region=region,
        max_kappa=args.max_kappa,
        modes=args.modes,
        out=args.out,
        budget=args.budget,
        seed=args.seed,
        workers=args.workers,
        scheduler=args.scheduler,
        grid=args.grid,
        bounds=_pairs(args.bounds, "--bounds") or None,
        fixed=fixed,
        size_expr=args.size_expr,
        closures=args.closures,
        resume=args.resume,
        force=args.force,
        progress=not (args.quiet or args.json),
    )
    if args.json:
        print(json.dumps({**res, "out": str(args.out)}, allow_nan=False))
        return 0
    c = res["counts"]
    print(
        f"{c['evaluations']} designs evaluated ({c['ok']} ok, {c['infeasible']} infeasible, {c['failed']} failed) "
        f"in {res['seconds']:.1f} s on {res['engine']}"
    )
    best = res.get("best")
    if best:
        label = "best design" if res.get("pareto") is None else f"Pareto set of {len(res['pareto'])}; its knee"
        ps = ", ".join(f"{k} = {v:.9g}" for k, v in best["params"].items())
        os_ = ", ".join(f"{k} = {v:.9g}" for k, v in best["objectives"].items() if v is not None)
        print(f"{label}: {ps}: {os_}")
    else:
        print("no design met the requirements (see report.md for the reasons)")
    print(f"wrote {', '.join(res.get('files', []))} to {args.out}")
    return 0


def register(sub) -> None:
    """Add the ``synthesize`` subcommand to ``sub``."""
    r = sub.add_parser(
        "synthesize",
        help="dimensional synthesis: the design parameters that condition a robot best (Dask)",
        description="Search a parametric robot's design parameters (m or rad) for the best-conditioned design "
        "(isotropy: the smallest kappa reached, the paper's criterion; kappa_max over a task region; GCI; "
        "workspace; size), with a task region every accepted design must reach. One objective: differential "
        "evolution then a Nelder-Mead polish; several: an NSGA-II Pareto front. Evaluations run on a Dask "
        "LocalCluster on 127.0.0.1 (or --scheduler). " + _EXAMPLE,
    )
    r.add_argument(
        "robot",
        metavar="ROBOT",
        help="a xacro file whose <xacro:arg>s are the parameters (sidecar X.closures.yaml or X.yaml beside "
        "X.urdf.xacro), or paper / assisted_pkm / orthoglide_2dof (parameters gamma1, theta1 in rad, length in m)",
    )
    r.add_argument(
        "--param",
        nargs=3,
        action="append",
        required=True,
        metavar=("NAME", "LO", "HI"),
        help="a searched parameter and its bounds (m or rad); repeat for several",
    )
    r.add_argument(
        "--set",
        nargs=2,
        action="append",
        metavar=("NAME", "VALUE"),
        help="hold another parameter at VALUE (m or rad) instead of its default",
    )
    r.add_argument("--frame", help="task frame (default tool)")
    r.add_argument("--reference", help="frame the task is measured in (default table for the paper, else world)")
    r.add_argument("--rows", choices=("xy", "xyz", "full"), default="xy", help="task rows (default xy)")
    r.add_argument(
        "--objective",
        action="append",
        choices=("isotropy", "kappa_max", "gci", "workspace", "size"),
        help="objective (repeat for a Pareto front; default isotropy)",
    )
    r.add_argument(
        "--region",
        nargs="+",
        metavar="SPEC",
        help="task region in the reference frame (m): point X Y [Z], box X0 Y0 X1 Y1, disk X Y R, or a file of points",
    )
    r.add_argument("--resolution", type=float, metavar="M", help="spacing of the checked region points, m")
    r.add_argument("--max-kappa", type=float, metavar="K", help="largest kappa allowed over the region")
    r.add_argument(
        "--modes",
        choices=("home", "any"),
        default="home",
        help="home: the home's assembly and working mode (default); any: each design's best mode at the region",
    )
    r.add_argument("--size-expr", metavar="EXPR", help="the size objective as an expression of the parameters")
    r.add_argument("--budget", type=int, default=200, metavar="N", help="about N evaluations (default 200)")
    r.add_argument("--seed", type=int, default=0, help="optimiser seed (default 0): same inputs, same designs")
    r.add_argument(
        "--grid", type=int, default=15, metavar="N", help="samples per actuated joint of the analyses (default 15)"
    )
    r.add_argument(
        "--bounds",
        nargs=3,
        action="append",
        metavar=("JOINT", "LO", "HI"),
        help="sampling bounds of an actuated joint for the analyses (m or rad)",
    )
    r.add_argument("--closures", metavar="YAML", help="closure sidecar of the xacro file (default found beside it)")
    r.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="Dask worker processes of the local cluster on 127.0.0.1 (default the CPU count; 0: in this process)",
    )
    r.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="an existing Dask scheduler (dask scheduler; dask worker tcp://HOST:PORT on each machine)",
    )
    r.add_argument(
        "--out", default="synthesis-results", metavar="DIR", help="output folder (default ./synthesis-results)"
    )
    r.add_argument("--resume", action="store_true", help="continue the interrupted run whose journal is in --out")
    r.add_argument("--force", action="store_true", help="replace files of the same name in --out")
    r.add_argument("--json", action="store_true", help="print synthesis.json on stdout instead of the summary")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd)
