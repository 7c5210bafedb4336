"""Type stub of the C module pkm.core._native (pkm/core/_native.c; see pkm/core/native.py)."""

from typing import Any

import numpy as np

PLAN_VERSION: int
#: The sha256 (hex) of the C source the module was built from (setup.py); absent from a module built
#: without -DPKM_NATIVE_SOURCE_SHA256 (pkm.core.native then does not use it).
SOURCE_SHA256: str
OK: int
UNCLOSED: int
NOT_CONVERGED: int
MODE: int
LIMITS: int
STEP: int
BAD_INPUT: int

def make_plan(ints: np.ndarray, doubles: np.ndarray) -> Any: ...
def make_plan6(ints: np.ndarray, doubles: np.ndarray, kinds: np.ndarray, extra: np.ndarray) -> Any: ...
def solve(plan: Any, q0: np.ndarray, out: np.ndarray, target: np.ndarray, tol: float) -> tuple[int, int]: ...
def evaluate(plan: Any, q: np.ndarray, target: np.ndarray, F: np.ndarray, G: np.ndarray) -> None: ...
def evaluate6(plan: Any, q: np.ndarray, F: np.ndarray, G: np.ndarray, exact: bool) -> None: ...
def forward(
    plan: Any, q0: np.ndarray, out: np.ndarray, tol2: float, max_iter: int, window: int
) -> tuple[int, int, float]: ...
def follow(
    plan: Any, q0: np.ndarray, trial: np.ndarray, out: np.ndarray, tol: float, newton_iter: int, contraction: float
) -> tuple[int, int]: ...
