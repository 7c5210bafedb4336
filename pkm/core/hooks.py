"""Extension points of the core for the layers above it.

The core knows no particular machine. A layer above (``pkm.paper`` for the
paper's machine) registers a *seed* function: ``fn(robot, actuated) -> q or None``
giving the configuration that :func:`pkm.core.forward.solve_closure` starts from
when the caller gives no seed (typically an analytic working mode). Functions
are tried in registration order; the first that returns a configuration wins;
with none, the seed is the neutral configuration with the actuated values set.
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
    """Register a seed function (once; registering it again does nothing).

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
    """The seed of forward kinematics when none is given: the first registered seed
    function's answer, else the neutral configuration with ``actuated`` set.

    Args:
        robot: A :class:`pkm.core.robot.ClosedLoopRobot`.
        actuated: Validated actuated values (m or rad), in ``robot.actuated`` order.

    Returns:
        A new configuration (nq,).
    """
    for fn in _seeds:
        q = fn(robot, actuated)
        if q is not None:
            q = np.array(q, dtype=float)
            q[robot.actuated_idx_q] = actuated
            return q
    import pinocchio as pin  # here: registering a hook must not load Pinocchio

    q = pin.neutral(robot.model)
    q[robot.actuated_idx_q] = actuated
    return q
