"""The paper's machine (Moreno & Pamanes 2011): design parameters, frames, the analytic
kinematics, the closed forms of A_op, B_op and J_op (eqs. 11-13) and their vectorized batch.

Importing this package changes nothing in the core: the machine's working-mode seed
(:mod:`pkm.paper.seed`) is given to each of its robots when it is loaded
(:class:`pkm.paper.robot.PaperRobot`)."""

from __future__ import annotations

import importlib

__all__ = ["analytic", "batch", "closed_form", "design", "frames", "robot", "seed"]


def __getattr__(name: str):
    """Submodules load on first attribute access (``pkm.paper.batch``)."""
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
