"""Shared pieces of the command line: the one-line-error parser, number formatting and
the design options every subcommand takes (angles in deg, lengths in m)."""

from __future__ import annotations

import argparse
import math

from pkm.errors import PkmError

__all__ = [
    "Parser",
    "UsageError",
    "design_args",
    "design_from",
    "fmt",
    "given",
    "load_robot",
    "robot_args",
    "short",
    "version",
]


class UsageError(PkmError):
    """Bad command-line options (argparse's complaint, one line)."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors raise :class:`UsageError` (``main`` prints one line, status 2)."""

    def error(self, message):
        raise UsageError(message)

    def _get_values(self, action, arg_strings):
        # argparse (3.11, 3.12) drops a "--" given as an option's value (``--feed=--``) and
        # hands over an empty list where one value belongs: refuse it as a missing value
        values = super()._get_values(action, arg_strings)
        if action.option_strings and action.nargs is None and isinstance(values, list):
            self.error(f"argument {'/'.join(action.option_strings)}: expected one argument")
        return values


def version() -> str:
    """The installed version of pkm-kinematics (defined once, in pyproject.toml)."""
    from pkm import __version__

    return __version__


def short(s, n: int = 200) -> str:
    """``str(s)`` cut to at most ``n`` characters (for messages quoting user input)."""
    s = str(s)
    return s if len(s) <= n else s[: n - 3] + "..."


def fmt(v: float, spec: str = ".4f") -> str:
    """Format a number, printing -0.0000 as 0.0000 (and inf/nan as such)."""
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    s = format(v, spec)
    return format(0.0, spec) if float(s) == 0 else s


def _finite(name: str, unit: str, lo: float = -1e6, hi: float = 1e6):
    """An argparse type: a finite float in [lo, hi] (``name`` and ``unit`` for the message)."""

    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid float value: {short(repr(text), 40)}") from None
        if not math.isfinite(v) or not lo <= v <= hi:
            raise argparse.ArgumentTypeError(
                f"{name} must be a finite number in [{lo:g}, {hi:g}] {unit}, got {short(text, 40)}"
            )
        return v

    conv.__name__ = name
    return conv


#: argparse types of the design options (bounded so that no formatting or arithmetic overflows)
ANGLE = _finite("angle", "deg", -3600.0, 3600.0)
LENGTH = _finite("length", "m", -1e3, 1e3)

_DESIGN_DESTS = ("gamma1", "theta1", "length", "rho1_limits", "rho2_limits", "rho3_limits")


def design_args(p: argparse.ArgumentParser, presets: bool = False) -> None:
    """Design options (defaults: the paper's Orthoglide, or the ``--design`` preset)."""
    if presets:
        p.add_argument(
            "--design",
            choices=("orthoglide", "symmetric"),
            default="orthoglide",
            help="preset: orthoglide (gamma1 45 deg) or symmetric (case 3, gamma1 60 deg)",
        )
    p.add_argument(
        "--gamma1", type=ANGLE, metavar="DEG", help="half the angle between the slider axes, deg (default 45)"
    )
    p.add_argument("--theta1", type=ANGLE, metavar="DEG", help="direction of the table axis from x0, deg (default 45)")
    p.add_argument("--length", type=LENGTH, metavar="M", help="link length L, m (default 1)")
    for i in (1, 2, 3):
        p.add_argument(
            f"--rho{i}-limits",
            type=LENGTH,
            nargs=2,
            metavar=("LO", "HI"),
            help=f"limits of rho{i}, m (default the paper's)",
        )
    if presets:
        p.add_argument("--no-table", action="store_true", help="the Orthoglide alone (fixed table)")


def given(args, dests=_DESIGN_DESTS) -> list[str]:
    """The options among ``dests`` that were given on the command line (as ``--opt-name``)."""
    return ["--" + d.replace("_", "-") for d in dests if getattr(args, d, None) is not None]


def design_from(args):
    """The design the options describe: a preset (or the paper's) with the given overrides."""
    from pkm.paper.design import PRESETS, Design

    base = PRESETS[getattr(args, "design", "orthoglide")]
    lims = tuple(tuple(getattr(args, f"rho{i}_limits") or base.rho_limits[i - 1]) for i in (1, 2, 3))
    pick = lambda v, d: d if v is None else v  # noqa: E731
    return Design.from_degrees(
        pick(args.gamma1, base.gamma1_deg),
        pick(args.theta1, base.theta1_deg),
        pick(args.length, base.length),
        lims,
        table=not getattr(args, "no_table", False),
    )


def robot_args(p: argparse.ArgumentParser) -> None:
    """The options of every command that loads a user's robot: which joints are actuated
    (replacing the sidecar's ``name_mot`` or the MJCF's ``<actuator>``) and which to leave
    free (MJCF springs; undriven joints, without the warning). Read by :func:`load_robot`."""
    p.add_argument(
        "--actuated",
        nargs="+",
        metavar="JOINT",
        help="actuated joints, in order (replace the sidecar's name_mot or the MJCF's <actuator>)",
    )
    p.add_argument(
        "--free",
        nargs="+",
        metavar="JOINT",
        default=[],
        help="joints to leave free: MJCF springs (held at springref otherwise), or joints no actuator "
        "drives (under-actuated robots; no warning about them)",
    )


def load_robot(args, source=None):
    """``pkm.load`` of ``args.robot`` (or ``source``) with the options of :func:`robot_args`."""
    from pkm.describe.bundled import load

    actuated = getattr(args, "actuated", None)
    free = tuple(getattr(args, "free", None) or ())
    src = args.robot if source is None else source
    if actuated is None and not free:
        return load(src)
    return load(src, actuated=actuated, free=free)
