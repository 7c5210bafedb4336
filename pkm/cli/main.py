"""Command-line interface: ``pkm-kinematics <command>``.

Angles are given and printed in degrees, lengths in m. Bad input prints one
line ``pkm-kinematics: error: ...`` on stderr and exits with status 2."""

from __future__ import annotations

import argparse
import sys

from pkm.cli import analyze, export, jacobian, plan, reproduce
from pkm.cli.common import Parser
from pkm.errors import PkmError

__all__ = ["build_parser", "main"]

#: built-in subcommand modules, each with ``register(sub)``
COMMANDS = (jacobian, reproduce, plan, export, analyze)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    p = Parser(prog="pkm-kinematics",
               description="Kinematic design of the 2-PRR Orthoglide with a translational table "
                           "(Moreno & Pamanes, 2011) on Pinocchio. Angles in deg, lengths in m.")
    sub = p.add_subparsers(dest="command", parser_class=Parser, required=True)
    for mod in COMMANDS:
        mod.register(sub)
    _plugins(sub)
    return p


def _plugins(sub) -> None:
    """Subcommands registered by other packages (entry points ``pkm_kinematics.commands``;
    ``viz`` registers ``view``). pkm itself imports no viewer."""
    from importlib.metadata import entry_points

    for ep in entry_points(group="pkm_kinematics.commands"):
        try:
            register = ep.load()
        except ImportError:
            continue
        register(sub)


def main(argv=None) -> int:
    """Entry point of ``pkm-kinematics``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except PkmError as exc:
        print(f"pkm-kinematics: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
