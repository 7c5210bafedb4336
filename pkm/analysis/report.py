"""The ``analysis.json`` document of an :class:`pkm.analysis.pipeline.Analysis` (plain JSON types).

Lengths in m, areas in m^2, actuated values in their joint's unit (m for a
prismatic joint, rad for a revolute one, listed in ``actuated_units``; revolute
values are repeated in degrees under ``*_deg``), kappa dimensionless.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["SCHEMA", "analysis_document", "joint_units", "summary_lines"]

#: Version of the document layout.
SCHEMA = "pkm-kinematics/analysis/1"


def joint_units(robot) -> list[str]:
    """``"m"`` or ``"rad"`` for each actuated joint (prismatic or not)."""
    out = []
    for name in robot.actuated:
        short = robot.model.joints[robot.model.getJointId(name)].shortname()
        out.append("m" if short.startswith("JointModelP") else "rad")
    return out


def _num(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _list(a, digits: int = 12):
    return [round(float(x), digits) + 0.0 for x in np.ravel(a)]  # + 0.0: no -0 in the report


def _deg(values, units):
    return [round(math.degrees(float(v)), 9) if u == "rad" else None for v, u in zip(values, units, strict=False)]


def analysis_document(a, robot) -> dict:
    """The JSON document of an analysis.

    Args:
        a: The :class:`Analysis`.
        robot: The robot it was computed for (joint units).
    """
    units = joint_units(robot)
    g = a.grid
    counts = a.samples.counts()
    sing = a.classes.counts()
    sing.update({f"{k}_loci": int(v.shape[0]) for k, v in a.loci.items()})
    finite = np.isfinite(a.kappa)
    tg = a.task_grid
    boundary_idx = np.flatnonzero(a.samples.status == 2)
    return {
        "schema": SCHEMA,
        "robot": a.robot,
        "frame": a.frame,
        "reference": a.reference,
        "rows": a.rows,
        "actuated": list(g.names),
        "actuated_units": units,
        "grid": {
            "shape": list(g.shape),
            "lower": _list(g.lower),
            "upper": _list(g.upper),
            "steps": _list(g.steps),
            "cell_volume": g.cell_volume,
        },
        "samples": {"total": g.size, **counts, "restarts": a.samples.restarts},
        "workspace_area_m2": _num(a.workspace_area),
        "workspace_area_methods_m2": {
            "jacobian_integral": _num(a.area_jacobian),
            "task_grid": _num(tg.area) if tg is not None else None,
            "sampling_error": _num(a.area_error),
            "task_grid_cell_m": _num(tg.cell) if tg is not None else None,
        },
        "kappa_min": _num(a.best.kappa),
        "kappa_min_actuated": _list(a.best.actuated),
        "kappa_min_actuated_deg": _deg(a.best.actuated, units),
        "kappa_min_point": _list(a.best_point),
        "kappa_min_sample": {"kappa": _num(a.best.sample_kappa), "actuated": _list(a.samples.actuated[a.best_sample])},
        "kappa_max": _num(np.max(a.kappa[finite])) if finite.any() else None,
        "gci": _num(a.gci),
        "gci_weighting": a.gci_weighting,
        "singularities": sing,
        "singularity_tolerance": a.tol,
        "passive_rank": a.classes.passive_rank,
        "boundary": {
            "samples": int(boundary_idx.size),
            "solved_next_to_boundary": int(np.sum(a.boundary)),
            "actuated": [_list(a.samples.actuated[k], 9) for k in boundary_idx[:2000]],
        },
        "seconds": {k: round(v, 4) for k, v in a.seconds.items()},
    }


def summary_lines(doc: dict) -> list[str]:
    """A short human summary of a document (for the CLI)."""
    s = doc["samples"]
    units = doc["actuated_units"]
    act = ", ".join(
        f"{n}={v:.6g} {u}" for n, v, u in zip(doc["actuated"], doc["kappa_min_actuated"], units, strict=False)
    )
    area = doc["workspace_area_m2"]
    m = doc["workspace_area_methods_m2"]
    lines = [
        f"{doc['robot']}: {doc['frame']} in {doc['reference']}, rows {doc['rows']}, grid "
        f"{'x'.join(map(str, doc['grid']['shape']))}: {s['solved']} of {s['total']} samples closed, "
        f"{s['boundary']} at the workspace boundary, {s['unreached']} unreached"
    ]
    if area is not None:
        both = ", ".join(
            f"{k.replace('_', ' ')} {v:.6g}"
            for k, v in m.items()
            if v is not None and k in ("jacobian_integral", "task_grid")
        )
        err = m.get("sampling_error")
        lines.append(f"workspace area {area:.6g} m^2" + (f" +- {err:.2g}" if err is not None else "") + f" ({both})")
    k = doc["kappa_min"]
    lines.append(
        f"kappa_min {k:.6g} at {act}; point {', '.join(f'{v:.6g}' for v in doc['kappa_min_point'])} m"
        if k is not None
        else "kappa_min: none finite"
    )
    lines.append(
        f"GCI {doc['gci']:.6g} ({doc['gci_weighting'].replace('_', ' ')} weighted); singular samples: "
        + ", ".join(f"{k} {v}" for k, v in doc["singularities"].items())
    )
    return lines
