"""Size bounds of planning, and the check of a sampled trajectory against actuator limits.

A plan is a sequence of actuator positions ``rho[k]`` (m) at times ``k dt`` (s),
starting and ending at rest. Its rates and accelerations are the finite
differences of those samples, with the machine at rest before the first and
after the last sample:

- rates ``(rho[k+1] - rho[k]) / dt`` must satisfy ``|.| <= vmax`` (m/s);
- accelerations ``(rho[k+1] - 2 rho[k] + rho[k-1]) / dt**2`` (with
  ``rho[-1] = rho[0]`` and ``rho[n] = rho[n-1]``) must satisfy ``|.| <= amax`` (m/s^2).
"""

from __future__ import annotations

import numpy as np

from pkm.errors import UnreachableError

__all__ = ["DEFAULT_AMAX_M_S2", "MAX_PATH_NODES", "MAX_SAMPLES", "check_limits", "finite_differences"]

#: largest number of time samples of a plan (a plan is refused before allocating more)
MAX_SAMPLES = 1_000_000
#: largest number of points of the geometric grid along the path
MAX_PATH_NODES = 400_000
#: default acceleration limit of every actuator, m/s^2
DEFAULT_AMAX_M_S2 = 1.0


def finite_differences(rho: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Rates (n+1, m) and accelerations (n, m) of samples ``rho`` (n, m), at rest before and after.

    Rates are between consecutive samples (including the rest before sample 0
    and after sample n-1, both zero); accelerations are at each sample.
    """
    rho = np.asarray(rho, float)
    padded = np.concatenate([rho[:1], rho, rho[-1:]], 0)
    v = np.diff(padded, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    return v, a


def check_limits(strategy: str, t: np.ndarray, rho: np.ndarray, vmax, amax, rtol: float = 1e-9) -> None:
    """Raise :class:`UnreachableError` naming the first sample whose rate or acceleration exceeds its limit.

    Args:
        strategy: Name used in the message.
        t: Uniform times (s).
        rho: Actuator positions (n, 3), m.
        vmax: Velocity limits (3,), m/s.
        amax: Acceleration limits (3,), m/s^2.
        rtol: Relative tolerance.
    """
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    v, a = finite_differences(rho, dt)
    vmax, amax = np.asarray(vmax, float), np.asarray(amax, float)
    for what, arr, lim, unit in (("rate", v, vmax, "m/s"), ("acceleration", a, amax, "m/s^2")):
        over = np.abs(arr) > lim * (1 + rtol)
        if over.any():
            k, i = (int(x) for x in np.argwhere(over)[0])
            k = min(k, t.size - 1)
            raise UnreachableError(
                f"{strategy}: sample {k} (t = {t[k]:.4g} s): rho{i + 1} {what} "
                f"{arr[k, i]:.4g} {unit} exceeds its limit {lim[i]:g} {unit}"
            )
