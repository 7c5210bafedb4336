"""Cooperative machining: follow a tool path on the workpiece with the table relocating it.

For every point p(s) of the path (table frame T, m; s the arc length) the tool
must be at p relative to the table; the table position rho3 is the free
coordinate and the sliders follow from the working-mode inverse kinematics,
``C = table_to_world(p, rho3)``, ``rho_{1,2} = inverse_rho(C)``, so every plan
reproduces the path exactly. The strategies choose rho3(s):

- ``fixed``: the table stays at ``rho3_start`` (fails when the path leaves W_o);
- ``least_norm``: rho3 integrated from the least-norm rates J^+ p' (eq. 7, z = 0);
- ``gradient``: eq. (7) with z = -gain grad kappa_op (null-space steering toward
  lower kappa_op, plus a push away from the rho3 limits);
- ``optimal``: dynamic programming over a fine rho3 grid minimising the worst
  kappa_op along the path, then smoothed (:mod:`pkm.planning.optimal`).

The timing is then the fastest within the programmed feed and the actuators'
velocity and acceleration limits (:mod:`pkm.planning.feed_profile`): the feed
is slowed at corners, where the actuators would exceed their limits, and at
both ends (the plan starts and ends at rest). Samples are ``dt`` apart; every
plan is checked on its samples (:func:`pkm.planning.limits.check_limits`):
joint limits, working mode, ``kappa_op <= kappa_max``, and the finite-difference
rates and accelerations within the limits. A path a strategy cannot follow
raises :class:`UnreachableError` naming the first failing sample and why.

Units: m, s, m/s, m/s^2 (the CLI converts mm/min feeds).
"""

from __future__ import annotations

import functools
import math
import numbers
import warnings
from dataclasses import dataclass, field

import numpy as np

from pkm.analysis.redundancy import kappa_gradient_z, resolve_rates
from pkm.errors import PkmError, SingularityError, UnreachableError
from pkm.paper.analytic import forward_c, gammas, inverse_rho
from pkm.paper.batch import kappa_2rows, kappa_points
from pkm.paper.closed_form import J_op
from pkm.paper.design import Design
from pkm.paper.frames import table_to_world
from pkm.planning import optimal as _opt
from pkm.planning.feed_profile import feed_profile, node_times, s_at
from pkm.planning.limits import (
    DEFAULT_AMAX_M_S2,
    MAX_PATH_NODES,
    MAX_SAMPLES,
    check_limits,
    finite_differences,
)
from pkm.planning.toolpath import ToolPath, short

__all__ = ["CORNER_ANGLE_RAD", "NODE_SPACING_M", "STRATEGIES", "Plan", "plan", "plan_all", "velocity_limits"]

STRATEGIES = ("fixed", "least_norm", "gradient", "optimal")
#: spacing of the geometric grid along the path, m (coarser for very long paths: MAX_PATH_NODES)
NODE_SPACING_M = 1e-3
#: fewest intervals of the geometric grid along a path (short paths get a finer spacing)
MIN_PATH_NODES = 16
#: a junction whose tangent turns by more than this is a corner (slowed to the corner speed), rad
CORNER_ANGLE_RAD = 1e-3
_RHO_P = np.array([0.5, 0.5, 0.5])
_MARGINS = ((0.97, 0.9), (0.9, 0.7), (0.8, 0.5), (0.6, 0.3))  # (velocity, acceleration) safety factors tried


@dataclass
class Plan:
    """A planned actuator trajectory, sampled every ``dt`` from rest to rest.

    Attributes:
        strategy: Its name.
        t: Times (s), uniform.
        points: Path samples on the table (n, 2), m.
        rho: Actuator positions (n, 3), m.
        rho_dot: Actuator rates (n, 3), m/s (central differences of ``rho``).
        kappa_op: Condition number of J_op per sample.
        summary: See :func:`plan`.
    """

    strategy: str
    t: np.ndarray
    points: np.ndarray
    rho: np.ndarray
    rho_dot: np.ndarray
    kappa_op: np.ndarray
    summary: dict = field(default_factory=dict)


# -- kinematics on the path ------------------------------------------------------------------
def _world(design: Design, p: np.ndarray, rho3: np.ndarray) -> np.ndarray:
    return table_to_world(design, p, rho3)


def _eval(design: Design, p: np.ndarray, rho3: np.ndarray) -> dict:
    """IK and kappa for samples p (..., 2) at table positions rho3 (...)."""
    ev = kappa_points(design, _world(design, p, np.asarray(rho3, float)))
    lo3, hi3 = design.rho_limits[2]
    ev["inside"] = ev["inside"] & (rho3 >= lo3 - 1e-12) & (rho3 <= hi3 + 1e-12)
    return ev


def _J(design: Design, rho: np.ndarray, C: np.ndarray) -> np.ndarray:
    g2, g3 = gammas(design, rho[..., 0], rho[..., 1], C)
    return J_op(design.gamma1, g2, g3, strict=False)


def _kappa_at(design: Design, rho: np.ndarray) -> float:
    C = forward_c(design, rho[0], rho[1], strict=False)
    if not np.all(np.isfinite(C)):
        return np.inf
    return float(kappa_2rows(_J(design, rho, C)[None])[0])


def _why(design: Design, p, rho3) -> str:
    """Why point p cannot be reached at table position rho3 (m)."""
    lo3, hi3 = design.rho_limits[2]
    if not lo3 - 1e-12 <= rho3 <= hi3 + 1e-12:
        return f"rho3 = {rho3:.6g} m is outside its limits [{lo3:g}, {hi3:g}]"
    rho = inverse_rho(design, _world(design, p, rho3), strict=False)
    if not np.all(np.isfinite(rho)):
        return "the point is out of the Orthoglide's reach (farther than L from a slider axis)"
    for i, (lo, hi) in enumerate(design.rho_limits[:2]):
        if not lo <= rho[i] <= hi:
            return f"rho{i + 1} would be {rho[i]:.6g} m, outside [{lo:g}, {hi:g}]"
    return "the working mode is lost (sin(gamma2 + gamma3) <= 0)"


def _check_reachable(design, strategy, where: str, s, p, rho3, kappa_max) -> dict:
    ev = _eval(design, p, rho3)
    bad = np.flatnonzero(~ev["inside"])
    if bad.size:
        k = int(bad[0])
        raise UnreachableError(
            f"{strategy}: sample {k} of the {where} (s = {s[k]:.6g} m, "
            f"p = ({p[k, 0]:.6g}, {p[k, 1]:.6g}) m): " + _why(design, p[k], rho3[k])
        )
    bad = np.flatnonzero(~(ev["kappa_op"] <= kappa_max))
    if bad.size:
        k = int(bad[0])
        raise UnreachableError(
            f"{strategy}: sample {k} of the {where} (s = {s[k]:.6g} m) is too close to a "
            f"singularity (kappa_op = {ev['kappa_op'][k]:.4g} > {kappa_max:g})"
        )
    return ev


# -- the geometric grid ------------------------------------------------------------------------
def _segments(path: ToolPath) -> list:
    if not isinstance(path, ToolPath):
        raise PkmError(f"path must be a ToolPath, got {type(path).__name__}")
    segs = [s for s in path.segments if s.length > 0]
    if not segs:
        raise PkmError("the tool path is empty")
    return segs


def _speeds(segs, feed, rapid) -> np.ndarray:
    return np.array([rapid if s.rapid else (s.feed_m_s or feed) for s in segs], float)


def _nodes(segs, speeds):
    """Arc lengths (n,), points (n, 2), speed caps (n,) and corner flags (n,) along the path."""
    lengths = np.array([s.length for s in segs])
    total = float(lengths.sum())
    # at most NODE_SPACING_M apart, closer on short paths (a 1 mm move gets MIN_PATH_NODES nodes, not
    # two at rest), farther on very long ones (at most MAX_PATH_NODES)
    h = max(min(NODE_SPACING_M, total / MIN_PATH_NODES), total / MAX_PATH_NODES * 1.001)
    s_parts, p_parts, cap_parts, corner = [], [], [], []
    s0 = 0.0
    prev_tan = None
    for j, (seg, L, v) in enumerate(zip(segs, lengths, speeds, strict=True)):
        m = max(1, math.ceil(L / h))
        loc = np.linspace(0.0, L, m + 1)[:-1]
        s_parts.append(s0 + loc)
        p_parts.append(seg.at(loc))
        c = np.full(m, v)
        t0, t1 = seg.tangents()
        flag = np.zeros(m, bool)
        if j:
            c[0] = min(v, speeds[j - 1])
            cosang = float(np.clip(prev_tan @ t0, -1.0, 1.0))
            flag[0] = math.acos(cosang) > CORNER_ANGLE_RAD
        cap_parts.append(c)
        corner.append(flag)
        prev_tan = t1
        s0 += L
    s_parts.append(np.array([s0]))
    p_parts.append(np.array([segs[-1].end], float))
    cap_parts.append(np.array([speeds[-1]]))
    corner.append(np.zeros(1, bool))
    return np.concatenate(s_parts), np.concatenate(p_parts), np.concatenate(cap_parts), np.concatenate(corner)


def _path_at(segs, s: np.ndarray) -> np.ndarray:
    """Points (n, 2) at arc lengths s (m) of the path."""
    cum = np.concatenate([[0.0], np.cumsum([g.length for g in segs])])
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(segs) - 1)
    out = np.empty((s.size, 2))
    for j in np.unique(idx):
        m = idx == j
        out[m] = segs[j].at(s[m] - cum[j])
    return out


# -- strategies --------------------------------------------------------------------------------
def _start_rho3(design, p0, rho3_start):
    if rho3_start is not None:
        return rho3_start
    lo3, hi3 = design.rho_limits[2]
    cand = np.linspace(lo3, hi3, 401)
    ev = _eval(design, np.broadcast_to(p0, (cand.size, 2)), cand)
    k = np.where(ev["inside"], ev["kappa_op"], np.inf)
    if not np.isfinite(k).any():
        raise UnreachableError(f"sample 0 (p = ({p0[0]:.6g}, {p0[1]:.6g}) m) is not reachable at any rho3")
    return float(cand[int(np.argmin(k))])


def _integrate(design, strategy, s, p, rho3_0, gain_s):
    """rho3(s) from eq. (7) per unit path length: least norm (gain 0) or null-space gradient steering."""
    lo3, hi3 = design.rho_limits[2]
    rho3 = np.empty(s.size)
    rho3[0] = rho3_0
    mid, half = 0.5 * (lo3 + hi3), 0.5 * (hi3 - lo3)
    for k in range(s.size - 1):
        ds = s[k + 1] - s[k]
        ev = _eval(design, p[k : k + 1], rho3[k : k + 1])
        if not ev["inside"][0]:
            raise UnreachableError(
                f"{strategy}: sample {k} of the path (s = {s[k]:.6g} m, "
                f"p = ({p[k, 0]:.6g}, {p[k, 1]:.6g}) m): " + _why(design, p[k], rho3[k])
            )
        rho = np.append(ev["rho"][0], rho3[k])
        J = _J(design, rho, _world(design, p[k], rho3[k]))
        z = None
        if gain_s:
            z = kappa_gradient_z(lambda r: _kappa_at(design, r), rho, gain=gain_s)
            if half > 0:
                z[2] += -gain_s * 4.0 * (rho3[k] - mid) / half**2
        try:
            rate = resolve_rates(J, (p[k + 1] - p[k]) / ds, z)
        except SingularityError as exc:
            raise UnreachableError(f"{strategy}: sample {k} of the path (s = {s[k]:.6g} m): {exc}") from None
        rho3[k + 1] = rho3[k] + ds * rate[2]
    return rho3


# -- argument checks ----------------------------------------------------------------------------
class _NotGiven:
    """Default of an argument whose every given value, None included, is checked."""

    def __repr__(self) -> str:
        return "<not given>"


_NOT_GIVEN = _NotGiven()


def _finite(v, name: str, what: str) -> float:
    """``v`` as a finite float (PkmError ``"{name} must be {what}"`` for anything else, huge ints too)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise PkmError(f"{name} must be {what}, got {short(v)}")
    try:
        x = float(v)
    except (OverflowError, ValueError, TypeError):
        raise PkmError(f"{name} must be {what}, got {short(v)}") from None
    if not math.isfinite(x):
        raise PkmError(f"{name} must be {what}, got {short(v)}")
    return x


def _positive(v, name: str, unit: str) -> float:
    what = f"a positive finite number in {unit}"
    x = _finite(v, name, what)
    if not x > 0:
        raise PkmError(f"{name} must be {what}, got {short(v)}")
    return x


def _limits3(v, name: str, unit: str, default) -> np.ndarray:
    if v is None:
        return np.array(default, float)
    if isinstance(v, numbers.Real) and not isinstance(v, bool):
        v = [v] * 3
    try:
        a = np.asarray(v)
        if a.dtype.kind not in "iuf":  # no strings, booleans or objects (huge ints)
            raise TypeError
        a = a.astype(float)
    except (TypeError, ValueError, OverflowError):
        raise PkmError(f"{name} must be one or three positive numbers in {unit}, got {short(v)}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)) or not np.all(a > 0):
        raise PkmError(f"{name} must be one or three positive finite numbers in {unit}, got {short(v)}")
    return a


def velocity_limits(design: Design) -> np.ndarray:
    """The actuators' velocity limits (m/s) written in the design's URDF (rho1, rho2, rho3)."""
    from pkm.describe.description import describe

    lim = {j.name: j.limits[3] for j in describe(design).joints if j.limits is not None}
    return np.array([lim["rho1"], lim["rho2"], lim["rho3"]], float)


def plan(
    design: Design,
    path: ToolPath,
    strategy: str = "optimal",
    feed_m_s: float = 0.02,
    dt: float = 0.05,
    vmax=None,
    amax=None,
    rho3_start=None,
    kappa_max: float = 100.0,
    gain: float | None = None,
    levels: int | None = None,
    rapid_m_s: float | None = None,
    progress: bool = False,
    feed=_NOT_GIVEN,
) -> Plan:
    """Plan actuator trajectories that follow ``path`` (table frame) within the actuator limits.

    Args:
        design: The machine's design (with its table).
        path: The tool path on the workpiece, m.
        strategy: One of :data:`STRATEGIES`.
        feed_m_s: Default feed, m/s (segments may carry their own); the
            largest path speed: the plan is slower where the limits require.
        dt: Sampling period, s (at most ``MAX_SAMPLES`` samples).
        vmax: Actuator velocity limits, m/s (one value or three); default the
            design's URDF limits (:func:`velocity_limits`: 2, 2 and 1 m/s).
        amax: Actuator acceleration limits, m/s^2 (one or three); default 1.
        rho3_start: Initial (for ``fixed`` constant) table position, m, for
            ``fixed`` (default 0), ``least_norm`` and ``gradient`` (default the
            best-conditioned at the first point); an error with ``optimal``.
        kappa_max: Largest kappa_op allowed (distance from singularities).
        gain: Null-space gain of ``gradient``, (m/s) per unit gradient at
            ``feed_m_s`` (None: 0.05); an error with other strategies.
        levels: Number of rho3 levels of ``optimal``, an integer from 3 to
            20001 (None: 801); an error with other strategies.
        rapid_m_s: Speed of G0 moves, m/s (None: 5 x ``feed_m_s``).
        progress: Draw a progress bar on stderr for long ``optimal`` plans
            (only when stderr is a terminal: :class:`pkm.util.progress.Progress`).
        feed: Deprecated name of ``feed_m_s`` (0.1.0); when given, it is used
            (and checked) instead of ``feed_m_s``.

    Returns:
        The plan. Its ``summary``: samples, dt_s, duration_s,
        nominal_duration_s (at the programmed feeds), feed_m_s, vmax_m_s,
        amax_m_s2, kappa_op_max/mean, table_travel_m, peak_speed_m_s and
        peak_acceleration_m_s2 (finite differences of the samples),
        worst_error_amplification (docs/model.md section 8 ratio), and for
        ``optimal`` levels, stations, kappa_op_max/mean_before_smoothing (the
        DP's) and smoothing_m.

    Raises:
        UnreachableError: the strategy cannot follow the path (first failing
            sample named); PkmError for bad arguments or a plan over the size limits.
    """
    if feed is not _NOT_GIVEN:
        warnings.warn("plan(feed=...) is deprecated: use feed_m_s (m/s)", DeprecationWarning, stacklevel=2)
        feed_m_s = _positive(feed, "feed", "m/s")
    if not isinstance(strategy, str) or strategy not in STRATEGIES:
        raise PkmError(f"strategy must be one of {', '.join(STRATEGIES)}, got {short(strategy)}")
    if not isinstance(design, Design):
        raise PkmError(f"design must be a Design, got {type(design).__name__}")
    if not design.table:
        raise PkmError("planning needs the table (rho3): the design has none")
    feed_m_s = _positive(feed_m_s, "feed_m_s", "m/s")
    dt = _positive(dt, "dt", "s")
    kappa_max = _positive(kappa_max, "kappa_max", "(dimensionless)")
    rapid_m_s = 5 * feed_m_s if rapid_m_s is None else _positive(rapid_m_s, "rapid_m_s", "m/s")
    vmax = _limits3(vmax, "vmax", "m/s", velocity_limits(design))
    amax = _limits3(amax, "amax", "m/s^2", [DEFAULT_AMAX_M_S2] * 3)
    if rho3_start is not None:
        if strategy == "optimal":
            raise PkmError("rho3_start does not apply to the optimal strategy (it chooses the table's start)")
        rho3_start = _finite(rho3_start, "rho3_start", "a finite number in m")
        lo3, hi3 = design.rho_limits[2]
        if not lo3 <= rho3_start <= hi3:
            raise PkmError(f"rho3_start = {rho3_start:.6g} m is outside the table's limits [{lo3:g}, {hi3:g}] m")
    if gain is not None and strategy != "gradient":
        raise PkmError(f"gain applies only to the gradient strategy, not {strategy}")
    if levels is not None and strategy != "optimal":
        raise PkmError(f"levels applies only to the optimal strategy, not {strategy}")
    gain = _finite(0.05 if gain is None else gain, "gain", "a finite number >= 0")
    if not gain >= 0:
        raise PkmError(f"gain must be a finite number >= 0, got {short(gain)}")
    levels = _opt.check_levels(801 if levels is None else levels)

    segs = _segments(path)
    speeds = _speeds(segs, feed_m_s, rapid_m_s)
    nominal = float(sum(g.length / v for g, v in zip(segs, speeds, strict=True)))
    need = nominal / dt + 2
    if not need <= MAX_SAMPLES:
        raise PkmError(
            f"the plan would take at least {need:.3g} samples (path {nominal:.4g} s at its feeds, "
            f"dt = {dt:g} s), more than the limit {MAX_SAMPLES}; raise dt or the feed"
        )
    s, p, cap, corner = _nodes(segs, speeds)

    extra = {}
    if strategy == "fixed":
        rho3 = np.full(s.size, 0.0 if rho3_start is None else rho3_start)
    elif strategy in ("least_norm", "gradient"):
        st = _opt.stations(s)  # about 5 mm steps, rho3 interpolated in between
        rho3 = np.interp(
            s,
            s[st],
            _integrate(
                design,
                strategy,
                s[st],
                p[st],
                _start_rho3(design, p[0], rho3_start),
                gain / feed_m_s if strategy == "gradient" else 0.0,
            ),
        )
    else:
        from pkm.util.progress import Progress

        ev_fn = functools.partial(_eval, design)
        # a bar for long DPs, drawn only on a terminal (pkm.util.progress), closed on errors too
        with Progress(10, enabled=bool(progress) and s.size * levels > 2e5) as bar:
            st, r3_st, k_st = _opt.dp_rho3(ev_fn, s, p, cap, design.rho_limits[2], vmax, kappa_max, levels, bar)
        rho3, sigma = _opt.smooth_rho3(ev_fn, s, p, st, r3_st, float(k_st.max()), kappa_max)
        extra = {
            "levels": levels,
            "stations": int(st.size),
            "kappa_op_max_before_smoothing": float(k_st.max()),
            "kappa_op_mean_before_smoothing": float(k_st.mean()),
            "smoothing_m": sigma,
        }
    ev = _check_reachable(design, strategy, "path", s, p, rho3, kappa_max)
    rho_nodes = np.concatenate([ev["rho"], rho3[:, None]], -1)

    last: UnreachableError | None = None
    for fv, fa in _MARGINS:
        x = feed_profile(s, rho_nodes, cap, corner, vmax * fv, amax * fa, dt)
        tn = node_times(s, x)
        n = math.ceil(tn[-1] / dt - 1e-9) + 1
        if n > MAX_SAMPLES:
            raise PkmError(
                f"the plan would take {n} samples ({tn[-1]:.4g} s at dt = {dt:g} s), "
                f"more than the limit {MAX_SAMPLES}; raise dt"
            )
        t = np.arange(n) * dt
        st_ = s_at(t, s, x, tn)
        pts = _path_at(segs, st_)
        r3 = np.interp(st_, s, rho3)
        evt = _check_reachable(design, strategy, "plan", st_, pts, r3, kappa_max)
        rho = np.concatenate([evt["rho"], r3[:, None]], -1)
        lims = np.array(design.rho_limits)
        if np.any(rho < lims[:, 0] - 1e-12) or np.any(rho > lims[:, 1] + 1e-12):
            raise UnreachableError(f"{strategy}: a sample leaves the joint limits")
        try:
            check_limits(strategy, t, rho, vmax, amax)
        except UnreachableError as exc:
            last = exc
            continue
        break
    else:
        assert last is not None  # _MARGINS is not empty: the loop ran and failed
        raise last
    return _finish(
        design,
        strategy,
        t,
        pts,
        rho,
        evt["kappa_op"],
        vmax,
        amax,
        dict(feed_m_s=feed_m_s, nominal_duration_s=nominal, **extra),
    )


def _finish(design, strategy, t, p, rho, kap, vmax, amax, extra) -> Plan:
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    rho_dot = np.gradient(rho, dt, axis=0) if t.size > 2 else np.zeros_like(rho)
    v, a = finite_differences(rho, dt) if t.size > 1 else (np.zeros((1, 3)), np.zeros((1, 3)))
    C = _world(design, p, rho[:, 2])
    J = _J(design, rho, C)
    sv = np.linalg.svd(J, compute_uv=False)
    # docs/model.md section 8: ratio of relative errors, worst direction: |J rho_p| / (|rho_p| sigma_min)
    amp = np.linalg.norm(J @ _RHO_P, axis=-1) / (np.linalg.norm(_RHO_P) * sv[:, -1])
    summary = {
        "strategy": strategy,
        "samples": int(t.size),
        "dt_s": dt,
        "duration_s": float(t[-1]),
        "nominal_duration_s": extra.pop("nominal_duration_s"),
        "feed_m_s": extra.pop("feed_m_s"),
        "vmax_m_s": [float(x) for x in vmax],
        "amax_m_s2": [float(x) for x in amax],
        "kappa_op_max": float(kap.max()),
        "kappa_op_mean": float(kap.mean()),
        "table_travel_m": float(np.abs(np.diff(rho[:, 2])).sum()),
        "peak_speed_m_s": [float(x) for x in np.abs(v).max(axis=0)],
        "peak_acceleration_m_s2": [float(x) for x in np.abs(a).max(axis=0)],
        "worst_error_amplification": float(amp.max()),
        **extra,
    }
    return Plan(strategy, t, p, rho, rho_dot, kap, summary)


def plan_all(design: Design, path: ToolPath, **kwargs) -> dict:
    """Every strategy on the same path: ``{name: Plan or UnreachableError}``.

    Strategy-specific arguments (``rho3_start``, ``gain``, ``levels``) are
    passed only to the strategies they apply to.
    """
    out: dict[str, Plan | UnreachableError] = {}
    only = {"rho3_start": ("fixed", "least_norm", "gradient"), "gain": ("gradient",), "levels": ("optimal",)}
    for s in STRATEGIES:
        kw = {k: v for k, v in kwargs.items() if k not in only or s in only[k]}
        try:
            out[s] = plan(design, path, s, **kw)
        except UnreachableError as exc:
            out[s] = exc
    return out
