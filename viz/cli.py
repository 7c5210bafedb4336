"""``pkm-kinematics view``: registered into pkm's CLI through an entry point."""

from __future__ import annotations

import os
import signal
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["register"]


def _static_target(arg: str, force: bool) -> Path:
    """The file ``--static`` names, checked before any server starts."""
    from pkm.errors import PkmError

    if not arg.strip():
        raise PkmError("--static needs a file name, got ''")
    p = Path(arg)
    if p.is_dir():
        raise PkmError(f"--static '{arg[:200]}' is a folder")
    if (p.exists() or p.is_symlink()) and not force:
        raise PkmError(f"'{arg[:200]}' already exists; refusing to replace it (use --force)")
    if not p.parent.is_dir():
        raise PkmError(f"folder of '{arg[:200]}' does not exist")
    return p


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` all or nothing (a temporary file renamed into place)."""
    from pkm.errors import PkmError

    fd, tmp = tempfile.mkstemp(prefix=".partial-", suffix=".html", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        raise PkmError(f"cannot write '{str(path)[:200]}': {exc.strerror or exc}; nothing was written") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _robot_values(robot, values) -> list[float]:
    """Actuated values of the API (m, rad) from the command line's (m, deg), or by default those
    of the robot's home configuration (else 0 where the limits allow it, else their middle)."""
    import math

    import numpy as np

    import pkm

    if values is None:  # the robot's home (pkm.core.home), else 0 or the middle of the limits
        try:
            return [float(v) for v in robot.actuated_values(robot.home)]
        except pkm.PkmError:
            from .viewer import _middle

            return [float(v) for v in _middle(robot)]
    if len(values) != len(robot.actuated):
        raise pkm.PkmError(
            f"--values takes {len(robot.actuated)} value(s), one per actuated joint "
            f"({', '.join(robot.actuated)}), got {len(values)}"
        )
    out = []
    for name, v in zip(robot.actuated, values, strict=True):
        jm = robot.model.joints[robot.model.getJointId(name)]
        prismatic = jm.shortname().replace("JointModel", "").startswith("P")
        out.append(float(v) if prismatic else math.radians(v))
    return [float(x) for x in np.asarray(out)]


def _cmd_view(args) -> int:
    import pkm
    from pkm.core.task import parse_axes
    from pkm.reproduction.cases import case

    from .viewer import Viewer, import_meshcat

    if args.robot is not None:
        paper = [f"--{n}" for n in ("case", "rho", "gamma1", "theta1") if getattr(args, n) is not None]
        if paper:
            raise pkm.PkmError(
                f"{', '.join(paper)} describe the paper's machine; give --values for ROBOT {args.robot[:200]!r}"
            )
    else:
        if args.values is not None:
            raise pkm.PkmError("--values applies to a ROBOT (the paper's machine takes --rho or --case)")
        if args.rho is None:
            extra = [f"--{n}" for n in ("gamma1", "theta1") if getattr(args, n) is not None]
            if extra:
                raise pkm.PkmError(f"{', '.join(extra)} cannot apply without --rho (a case fixes the design)")
    if args.force and args.static is None:
        raise pkm.PkmError("--force applies only with --static")
    if args.rows is not None:
        parse_axes(args.rows)  # a clear error before anything starts
    target = None if args.static is None else _static_target(args.static, args.force)
    try:
        import_meshcat()
    except ImportError as exc:
        raise pkm.PkmError(str(exc)) from None
    if args.robot is not None:
        from pkm.describe.bundled import load

        robot = load(args.robot)
        rho = _robot_values(robot, args.values)
    elif args.rho is not None:
        g1 = 45.0 if args.gamma1 is None else args.gamma1
        t1 = 45.0 if args.theta1 is None else args.theta1
        robot = pkm.load("assisted_pkm", gamma1_deg=g1, theta1_deg=t1)
        rho = args.rho
    else:
        c = case(args.case or 1)
        robot, rho = pkm.load_design(c.design), list(c.rho)
    from .viewer import default_task

    default_task(robot, args.frame, args.reference, args.rows)  # unknown frames named before any server starts
    robot.forward(rho)  # a clear error before any server starts
    with Viewer(robot, frame=args.frame, reference=args.reference, rows=args.rows) as v:
        v.display(rho)
        label = (
            "kappa_op"
            if getattr(robot, "design", None) is not None and args.frame is None and args.rows is None
            else f"kappa of {v.frame} in {v.reference}, rows {v.rows}"
        )
        if target is not None:
            _write_atomic(target, v.static_html())
            print(f"wrote {args.static} ({label} = {v.kappa:.4f})")
            return 0
        print(f"serving {v.url} ({label} = {v.kappa:.4f}); Ctrl-C to stop", flush=True)

        def _stop(*_):
            raise KeyboardInterrupt

        # also when started with SIGINT ignored (background job); SIGHUP: the terminal closed
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, _stop)
        try:
            while v.server.running:
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("stopped", file=sys.stderr)
    return 0


def register(sub) -> None:
    """Add the ``view`` subcommand to pkm-kinematics' subparsers."""
    from pkm.cli.common import ANGLE, LENGTH

    v = sub.add_parser(
        "view",
        help="show a configuration of any robot in MeshCat (loopback server or static HTML)",
        description="Show a closed configuration in MeshCat: a server on 127.0.0.1 until Ctrl-C, or a "
        "self-contained HTML page; the camera frames the whole robot, kappa is that of the task rows. "
        "Example: pkm-kinematics view examples/biglide.urdf --values 0.05 -0.05 --static biglide.html "
        "(or the paper's machine: pkm-kinematics view --case 3 --static case3.html)",
    )
    v.add_argument(
        "robot",
        nargs="?",
        metavar="ROBOT",
        help="bundled robot name or a URDF/MJCF path, as pkm.load takes it (default: the paper's machine)",
    )
    v.add_argument(
        "--values",
        type=float,
        nargs="+",
        metavar="V",
        help="with ROBOT: actuated joint values in sidecar order, m (prismatic) or deg (revolute); "
        "default the robot's home",
    )
    v.add_argument("--frame", help="task frame (default the robot's: tool, effector, ...)")
    v.add_argument("--reference", help="frame the task is measured in (default table or world)")
    v.add_argument("--rows", help="task rows of kappa: xy, xyz, full or names such as x,y,rz (default the robot's)")
    src = v.add_mutually_exclusive_group()
    src.add_argument("--case", type=int, choices=(1, 2, 3), help="one of the paper's cases (default 1)")
    src.add_argument("--rho", type=LENGTH, nargs=3, metavar=("R1", "R2", "R3"), help="slider positions, m")
    v.add_argument("--gamma1", type=ANGLE, metavar="DEG", help="with --rho: gamma1, deg (default 45)")
    v.add_argument("--theta1", type=ANGLE, metavar="DEG", help="with --rho: theta1, deg (default 45)")
    v.add_argument("--static", metavar="FILE.html", help="write a self-contained page and exit")
    v.add_argument("--force", action="store_true", help="with --static: replace an existing file")
    v.set_defaults(func=_cmd_view)
