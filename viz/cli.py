"""``pkm-kinematics view``: registered into pkm's CLI through an entry point."""

from __future__ import annotations

import signal
import sys
import time

__all__ = ["register"]


def _cmd_view(args) -> int:
    import pkm
    from pkm.reproduction.cases import case

    from .viewer import Viewer, import_meshcat

    try:
        import_meshcat()
    except ImportError as exc:
        raise pkm.PkmError(str(exc)) from None
    if args.rho is not None:
        robot = pkm.load("assisted_pkm", gamma1_deg=args.gamma1, theta1_deg=args.theta1)
        rho = args.rho
        robot.forward(rho)  # a clear error before any server starts
    else:
        c = case(args.case or 1)
        robot, rho = pkm.load_design(c.design), c.rho
    with Viewer(robot) as v:
        v.display(rho)
        if args.static:
            v.save_static(args.static)
            print(f"wrote {args.static} (kappa_op = {v.kappa:.4f})")
            return 0
        print(f"serving {v.url} (kappa_op = {v.kappa:.4f}); Ctrl-C to stop", flush=True)

        def _stop(*_):
            raise KeyboardInterrupt

        signal.signal(signal.SIGINT, _stop)  # also when started with SIGINT ignored (background job)
        signal.signal(signal.SIGTERM, _stop)
        try:
            while v.server.running:
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("stopped", file=sys.stderr)
    return 0


def register(sub) -> None:
    """Add the ``view`` subcommand to pkm-kinematics' subparsers."""
    v = sub.add_parser("view", help="show a configuration in MeshCat (loopback server or static HTML)")
    src = v.add_mutually_exclusive_group()
    src.add_argument("--case", type=int, choices=(1, 2, 3), help="one of the paper's cases (default 1)")
    src.add_argument("--rho", type=float, nargs=3, metavar=("R1", "R2", "R3"), help="slider positions, m")
    v.add_argument("--gamma1", type=float, default=45.0, metavar="DEG", help="with --rho: gamma1, deg")
    v.add_argument("--theta1", type=float, default=45.0, metavar="DEG", help="with --rho: theta1, deg")
    v.add_argument("--static", metavar="FILE.html", help="write a self-contained page and exit")
    v.set_defaults(func=_cmd_view)
