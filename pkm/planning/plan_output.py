"""Files of ``pkm-kinematics plan``: CSV trajectories, summary table, plots (all-or-nothing)."""

from __future__ import annotations

import json
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np

from pkm.util.staging import staged_output

__all__ = ["CSV_HEADER", "write_plans"]

CSV_HEADER = "t, rho1, rho2, rho3, rho1_dot, rho2_dot, rho3_dot"


def _csv(plan, path: Path) -> None:
    data = np.column_stack([plan.t, plan.rho, plan.rho_dot])
    np.savetxt(path, data, delimiter=", ", header=CSV_HEADER + "  # s, m, m/s", comments="", fmt="%.12g")
    # the header row is exactly CSV_HEADER followed by the units note
    text = path.read_text().splitlines()
    text[0] = CSV_HEADER
    path.write_text("\n".join(text) + "\n")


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
    L = ["| strategy | max κ_op | mean κ_op | table travel (m) | peak speeds ρ̇1, ρ̇2, ρ̇3 (m/s) | worst error amplification |",
         "|---|---|---|---|---|---|"]
    for s, p in plans.items():
        m = p.summary
        L.append(f"| {s} | {m['kappa_op_max']:.4f} | {m['kappa_op_mean']:.4f} | {m['table_travel_m']:.4f} | "
                 + ", ".join(f"{v:.4f}" for v in m["peak_speed_m_s"]) + f" | {m['worst_error_amplification']:.4f} |")
    for s, e in failures.items():
        L.append(f"| {s} | cannot follow the path: {e} | | | | |")
    return "\n".join(L) + "\n"


def write_plans(plans: dict, failures: dict, out, design=None, path=None, animate: bool = True) -> list[Path]:
    """Write every successful plan and the comparison into ``out``.

    Files: ``plan_<strategy>.csv`` (header ``t, rho1, rho2, rho3, rho1_dot,
    rho2_dot, rho3_dot``; s, m, m/s), ``summary.json``, ``summary.md``,
    ``kappa_vs_time.png``, ``actuators_<strategy>.png`` and, when a plugin for
    the entry-point group ``pkm_kinematics.plan_animations`` is installed (viz),
    ``animation_<strategy>.html``.
    """
    out = Path(out)
    with staged_output(out, None) as stage:
        for s, p in plans.items():
            _csv(p, stage / f"plan_{s}.csv")
        _plots(plans, stage)
        if animate and design is not None:
            for ep in entry_points(group="pkm_kinematics.plan_animations"):
                try:
                    writer = ep.load()
                except ImportError:
                    continue
                for s, p in plans.items():
                    writer(design, p, stage / f"animation_{s}.html")
        (stage / "summary.md").write_text(_markdown(plans, failures))
        (stage / "summary.json").write_text(json.dumps(
            {"plans": {s: p.summary for s, p in plans.items()}, "failures": {s: str(e) for s, e in failures.items()}},
            indent=2))
        names = sorted(q.name for q in stage.iterdir())
    return [out / n for n in names]
