"""Files of ``pkm-kinematics plan``: CSV trajectories, summary table, plots (all-or-nothing).

Every CSV is read back after writing and checked against the velocity and
acceleration limits (:func:`pkm.planning.limits.check_limits`) before any file
is moved into the output folder.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np

from pkm.errors import PkmWarning
from pkm.planning.limits import check_limits
from pkm.util.staging import staged_output

__all__ = ["CSV_HEADER", "VIZ_HINT", "clean_numbers", "read_plan_csv", "write_plans"]

#: header row of ``plan_<strategy>.csv`` (columns in s, m, m/s)
CSV_HEADER = "t,rho1,rho2,rho3,rho1_dot,rho2_dot,rho3_dot"
#: how to get the animation pages when the viewer is not installed
VIZ_HINT = "install the viewer for the animation pages: pip install 'pkm-kinematics[viz]'"
_FMT = "%.12g"


def clean_numbers(v):
    """``v`` (nested dicts/lists of floats) with every float at 12 significant digits (no ``59.99999999999999``)."""
    if isinstance(v, dict):
        return {k: clean_numbers(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [clean_numbers(x) for x in v]
    if isinstance(v, float) and math.isfinite(v):
        return float(f"{v:.12g}")
    return v


def _csv(plan, path: Path) -> None:
    data = np.column_stack([plan.t, plan.rho, plan.rho_dot])
    np.savetxt(path, data, delimiter=",", header=CSV_HEADER, comments="", fmt=_FMT)


def read_plan_csv(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (s), rho (n, 3) m, rho_dot (n, 3) m/s) of a written plan."""
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return data[:, 0], data[:, 1:4], data[:, 4:7]


def _plots(plans: dict, out: Path) -> list[str]:
    from pkm.reproduction.figures import _plt

    plt = _plt()
    names = []
    fig, ax = plt.subplots(figsize=(7, 4))
    for s, p in plans.items():
        ax.plot(p.t, p.kappa_op, label=s)
    ax.set(xlabel="t (s)", ylabel="κ_op", title="Condition number of J_op along the path")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.savefig(out / "kappa_vs_time.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    names.append("kappa_vs_time.png")
    for s, p in plans.items():
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for i in range(3):
            a1.plot(p.t, p.rho[:, i], label=f"ρ{i + 1}")
            a2.plot(p.t, p.rho_dot[:, i], label=f"ρ̇{i + 1}")
        a1.set(ylabel="position (m)", title=f"Actuators, strategy {s}")
        a2.set(xlabel="t (s)", ylabel="rate (m/s)")
        for a in (a1, a2):
            a.legend()
            a.grid(alpha=0.3)
        fig.savefig(out / f"actuators_{s}.png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        names.append(f"actuators_{s}.png")
    return names


def _markdown(plans: dict, failures: dict) -> str:
    L = [
        "| strategy | duration (s) | max κ_op | mean κ_op | table travel (m) | peak speeds ρ̇1, ρ̇2, ρ̇3 (m/s) "
        "| peak accelerations (m/s²) | worst error amplification |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s, p in plans.items():
        m = p.summary
        L.append(
            f"| {s} | {m['duration_s']:.2f} | {m['kappa_op_max']:.4f} | {m['kappa_op_mean']:.4f} | "
            f"{m['table_travel_m']:.4f} | "
            + ", ".join(f"{v:.4f}" for v in m["peak_speed_m_s"])
            + " | "
            + ", ".join(f"{v:.3f}" for v in m["peak_acceleration_m_s2"])
            + f" | {m['worst_error_amplification']:.4f} |"
        )
    for s, e in failures.items():
        L.append(f"| {s} | cannot follow the path: {e} | | | | | | |")
    for s, p in plans.items():
        m = p.summary
        if "kappa_op_max_before_smoothing" in m:
            L.append("")
            L.append(
                f"{s}: DP over {m['levels']} rho3 levels at {m['stations']} stations: max κ_op "
                f"{m['kappa_op_max_before_smoothing']:.4f} (mean {m['kappa_op_mean_before_smoothing']:.4f}); "
                f"after smoothing over {m['smoothing_m'] * 1000:g} mm of path: max {m['kappa_op_max']:.4f} "
                f"(mean {m['kappa_op_mean']:.4f})."
            )
    if plans:
        m = next(iter(plans.values())).summary
        L.append("")
        L.append(
            f"Limits: velocity {', '.join(f'{v:g}' for v in m['vmax_m_s'])} m/s, acceleration "
            f"{', '.join(f'{v:g}' for v in m['amax_m_s2'])} m/s² (checked on the written samples); "
            f"sampling period {m['dt_s']:g} s."
        )
    return "\n".join(L) + "\n"


def _animation_writers(note: Callable[[str], None]) -> list:
    writers = []
    for ep in entry_points(group="pkm_kinematics.plan_animations"):
        try:
            writers.append(ep.load())
        except ImportError:
            note(VIZ_HINT)
    return writers


def write_plans(
    plans: dict,
    failures: dict,
    out,
    design=None,
    path=None,
    animate: bool = True,
    force: bool = False,
    note: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write every successful plan and the comparison into ``out`` (all or nothing).

    Files: ``plan_<strategy>.csv`` (header :data:`CSV_HEADER`; s, m, m/s),
    ``summary.json`` (written last), ``summary.md``, ``kappa_vs_time.png``,
    ``actuators_<strategy>.png`` and, when a plugin for the entry-point group
    ``pkm_kinematics.plan_animations`` loads (the viewer, ``[viz]`` extra),
    ``animation_<strategy>.html``. Without the viewer everything else is
    written and ``note`` receives :data:`VIZ_HINT` (default: a :class:`PkmWarning`).

    Args:
        force: Replace files of the same name already in ``out``.

    Raises:
        UnreachableError: a written CSV exceeds its plan's limits (nothing is written).
        PkmError: ``out`` cannot be written, or holds a file of the same name (without ``force``).
    """
    notes: list[str] = []

    def _note(msg: str) -> None:
        if msg not in notes:
            notes.append(msg)

    order: list[str] = []
    with staged_output(out, order, force=force) as stage:
        for s, p in plans.items():
            _csv(p, stage / f"plan_{s}.csv")
            t, rho, _ = read_plan_csv(stage / f"plan_{s}.csv")
            check_limits(f"{s} (written)", t, rho, p.summary["vmax_m_s"], p.summary["amax_m_s2"], rtol=1e-6)
        _plots(plans, stage)
        if animate and design is not None and plans:
            for writer in _animation_writers(_note):
                try:
                    for s, p in plans.items():
                        writer(design, p, stage / f"animation_{s}.html")
                except ImportError:
                    for s in plans:
                        (stage / f"animation_{s}.html").unlink(missing_ok=True)
                    _note(VIZ_HINT)
        (stage / "summary.md").write_text(_markdown(plans, failures))
        (stage / "summary.json").write_text(
            json.dumps(
                clean_numbers(
                    {
                        "plans": {s: p.summary for s, p in plans.items()},
                        "failures": {s: str(e) for s, e in failures.items()},
                    }
                ),
                indent=2,
            )
            + "\n"
        )
        names = sorted(q.name for q in stage.iterdir())
        order.extend([n for n in names if n != "summary.json"] + ["summary.json"])
    out = Path(out)  # checked by staged_output ("" is an error, not the current folder)
    for msg in notes:
        if note is None:
            warnings.warn(msg, PkmWarning, stacklevel=2)
        else:
            note(msg)
    return [out / n for n in order]
