"""The paper's machine (Moreno & Pamanes 2011): design parameters, frames, the analytic
kinematics, the closed forms of A_op, B_op and J_op (eqs. 11-13) and their vectorized batch.

Importing this package registers the machine's working-mode seed with the core
(:func:`pkm.core.hooks.register_seed`, see :mod:`pkm.paper.seed`)."""

from __future__ import annotations

import importlib

__all__ = ["analytic", "batch", "closed_form", "design", "frames", "robot", "seed"]


def _register() -> None:
    from pkm.core.hooks import register_seed
    from pkm.paper.seed import working_mode_seed

    register_seed(working_mode_seed)


_register()


def __getattr__(name: str):
    """Submodules load on first attribute access (``pkm.paper.batch``)."""
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
