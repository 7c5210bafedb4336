"""Files of ``pkm-kinematics plan PATH --robot ROBOT``: the CSV trajectory, the summary, the figures.

All or nothing (:func:`pkm.util.staging.staged_output`); the CSV is read back and its
samples checked against the joints' velocity limits and the actuators' acceleration
limits (:func:`pkm.planning.limits.check_limits`) before anything is moved into place.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pkm.planning.limits import check_limits
from pkm.planning.plan_output import clean_numbers
from pkm.util.staging import staged_output

__all__ = ["ROBOT_PLAN_FILES", "csv_header", "read_robot_plan_csv", "write_robot_plan"]

#: Files written (summary.json last).
ROBOT_PLAN_FILES = ("plan.csv", "summary.md", "joints.png", "kappa_vs_time.png", "path.png", "summary.json")
_FMT = "%.12g"


def csv_header(plan) -> str:
    """``t``, every checked joint's value, then its rate (s, m or rad, m/s or rad/s)."""
    return ",".join(["t", *plan.joints, *(f"{n}_dot" for n in plan.joints)])


def _columns(plan) -> np.ndarray:
    x = plan.q[:, plan.columns]
    dt = plan.summary["dt_s"] or 1.0
    xd = np.gradient(x, dt, axis=0) if x.shape[0] > 2 else np.zeros_like(x)
    return np.column_stack([plan.t, x, xd])


def read_robot_plan_csv(path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(joint names, t (s), joint values (n, k)) of a written ``plan.csv``."""
    with open(path, encoding="utf-8") as f:
        head = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    k = (len(head) - 1) // 2
    return head[1 : 1 + k], data[:, 0], data[:, 1 : 1 + k]


def _markdown(plan) -> str:
    m = plan.summary
    lines = [
        f"# Plan of {m['robot']}: {m['frame']} in {m['reference']}, rows {m['rows']}",
        "",
        f"{m['samples']} samples every {m['dt_s']:g} s, {m['duration_s']:.3f} s "
        f"(at the programmed feeds {m['nominal_duration_s']:.3f} s); largest task error "
        f"{m['path_error_max']:.3g} (m or rad); kappa max {m['kappa_max']:.4f}, mean {m['kappa_mean']:.4f}.",
        "",
        "| joint | URDF velocity limit | peak rate | peak acceleration | acceleration limit |",
        "|---|---|---|---|---|",
    ]
    na = len(m["actuated"])
    for i, n in enumerate(m["joints"]):
        acc = f"{m['peak_acceleration'][i]:.4g}" if i < na else ""
        lim = f"{m['amax'][i]:g}" if i < na else ""
        lines.append(f"| {n} | {m['vmax'][i]:g} | {m['peak_rate'][i]:.4g} | {acc} | {lim} |")
    lines += ["", "Units: m, m/s, m/s² for prismatic joints; rad, rad/s, rad/s² for revolute ones."]
    return "\n".join(lines) + "\n"


def _figures(plan, stage: Path) -> None:
    from pkm.reproduction.figures import _plt

    plt = _plt()
    m = plan.summary
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for i, n in enumerate(m["actuated"]):
        a1.plot(plan.t, plan.values[:, i], label=n)
        a2.plot(plan.t, plan.rates[:, i], label=n)
    a1.set(ylabel="value (m or rad)", title=f"Actuators of {m['robot']}")
    a2.set(xlabel="t (s)", ylabel="rate (m/s or rad/s)")
    for a in (a1, a2):
        a.legend()
        a.grid(alpha=0.3)
    fig.savefig(stage / "joints.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(plan.t, plan.kappa)
    ax.set(xlabel="t (s)", ylabel="κ", title=f"Condition number of the task Jacobian (rows {m['rows']})")
    ax.grid(alpha=0.3)
    fig.savefig(stage / "kappa_vs_time.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.plot(plan.points[:, 0] * 1000, plan.points[:, 1] * 1000, ".-", ms=2)
    ax.set(xlabel="x (mm)", ylabel="y (mm)", title=f"Path of {m['frame']} in {m['reference']} (samples)")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    fig.savefig(stage / "path.png", dpi=110, bbox_inches="tight")
    plt.close(fig)


def write_robot_plan(plan, out, force: bool = False) -> list[Path]:
    """Write :data:`ROBOT_PLAN_FILES` of a :class:`~pkm.planning.robot_plan.RobotPlan` into ``out``.

    Raises:
        UnreachableError: the written samples exceed a limit (nothing is written).
        PkmError: ``out`` cannot be written, or holds a file of the same name (without ``force``).
    """
    m = plan.summary
    na = len(m["actuated"])
    amax = np.concatenate([m["amax"], np.full(len(m["joints"]) - na, np.inf)])
    with staged_output(out, list(ROBOT_PLAN_FILES), force=force) as stage:
        np.savetxt(stage / "plan.csv", _columns(plan), delimiter=",", header=csv_header(plan), comments="", fmt=_FMT)
        _, t, x = read_robot_plan_csv(stage / "plan.csv")
        check_limits("plan (written)", t, x, m["vmax"], amax, rtol=1e-6)
        _figures(plan, stage)
        (stage / "summary.md").write_text(_markdown(plan), encoding="utf-8")
        (stage / "summary.json").write_text(json.dumps(clean_numbers(m), indent=2) + "\n", encoding="utf-8")
    return [Path(out) / f for f in ROBOT_PLAN_FILES]
