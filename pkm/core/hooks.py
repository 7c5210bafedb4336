"""Extension points of the core for the layers above it: seeds of forward kinematics.

The core knows no particular machine. The seed of a forward solve without a seed is,
in order:

1. the robot's own ``seed_function`` (``fn(robot, actuated) -> q or None``), given to
   that robot by the layer that loads it (the paper's machines get their analytic
   working mode, :mod:`pkm.paper.seed`, from :class:`pkm.paper.robot.PaperRobot`);
2. the first answer of the seed functions registered here with :func:`register_seed`
   (by a user, explicitly: no module of the package registers one, so importing a
   module never changes what ``forward`` returns);
3. home's configuration continued to the actuated values (home's assembly mode,
   :func:`pkm.core.home.branch_seed`), or the neutral configuration for a robot
   without a home.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

__all__ = ["SeedFn", "default_seed", "register_seed", "seed_functions", "unregister_seed"]

#: ``fn(robot, actuated) -> q (nq,) or None`` (actuated: validated values, m or rad).
SeedFn = Callable[[object, np.ndarray], "np.ndarray | None"]

_lock = threading.Lock()
_seeds: tuple = ()


def register_seed(fn: SeedFn) -> SeedFn:
    """Register a seed function for every robot (once; registering it again does nothing).

    Prefer a robot's own ``seed_function`` (set by the code that loads it).

    Returns:
        ``fn``, so that it can be used as a decorator.
    """
    global _seeds
    if not callable(fn):
        raise TypeError(f"a seed function must be callable, got {type(fn).__name__}")
    with _lock:
        if fn not in _seeds:
            _seeds = (*_seeds, fn)
    return fn


def unregister_seed(fn: SeedFn) -> None:
    """Remove a registered seed function (no error when it is not registered)."""
    global _seeds
    with _lock:
        _seeds = tuple(f for f in _seeds if f is not fn)


def seed_functions() -> tuple:
    """The registered seed functions, in the order they are tried."""
    return _seeds


def default_seed(robot, actuated: np.ndarray) -> np.ndarray:
    """The seed of forward kinematics when none is given (see the module docstring).

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        actuated: Validated actuated values (m or rad), in ``robot.actuated`` order.

    Returns:
        A new configuration (nq,), the actuated values set.

    Raises:
        UnreachableError: home's assembly mode does not reach ``actuated``, or from a
            seed function.
    """
    own = getattr(robot, "seed_function", None)
    for fn in ((own,) if own is not None else ()) + _seeds:
        q = fn(robot, actuated)
        if q is not None:
            q = np.array(q, dtype=float)
            q[robot.actuated_idx_q] = actuated
            return q
    from pkm.core.home import branch_seed  # here: registering a hook must not load Pinocchio

    q = branch_seed(robot, actuated)
    q[robot.actuated_idx_q] = actuated
    return q
