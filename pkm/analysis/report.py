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
SCHEMA = "pkm-kinematics/analysis/2"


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
    occ = a.occupancy
    boundary_idx = np.flatnonzero(a.samples.status == 2)
    info = a.samples.search or {}
    d = len(a.coords)
    return {
        "schema": SCHEMA,
        "robot": a.robot,
        "frame": a.frame,
        "reference": a.reference,
        "rows": a.rows,
        "rows_list": list(a.task.axes),
        "length_m": _num(a.length),
        "actuated": list(g.names),
        "actuated_units": units,
        "grid": {
            "shape": list(g.shape),
            "lower": _list(g.lower),
            "upper": _list(g.upper),
            "steps": _list(g.steps),
            "cell_volume": g.cell_volume,
        },
        "samples": {
            "total": g.size,
            **counts,
            "restarts": a.samples.restarts,
            "crossings_refused": int(info.get("crossings", 0)),
        },
        "search": a.search,
        "workspace_area_m2": _num(a.workspace_area),
        "workspace_error_m2": _num(a.area_error),
        "workspace_volume_m3": _num(a.workspace_volume),
        "workspace_error_m3": _num(a.volume_error),
        "workspace": {
            "coordinates": list(a.coords),
            "method": "task_occupancy" if occ is not None else None,
            "cell_m": _num(occ.cell) if occ is not None else None,
            "forward_cells": occ.forward_cells if occ is not None else None,
            "ik_cells": occ.ik_cells if occ is not None else None,
            "ik_tried": occ.ik_tried if occ is not None else None,
            "ik_exhausted": occ.ik_exhausted if occ is not None else None,
            "jacobian_integral_m2": _num(a.area_jacobian),
        },
        "pieces": [
            {
                "samples": p.samples,
                f"measure_{'m2' if d == 2 else 'm3'}": _num(p.measure),
                f"error_{'m2' if d == 2 else 'm3'}": _num(p.error),
                "kappa_min": _num(p.kappa_min),
                "kappa_min_actuated": _list(a.samples.actuated[p.best_sample]),
            }
            for p in a.pieces[:100]
        ],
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


def _pm(v: float, e: float | None) -> str:
    return f"{v:.6g}" + (f" +- {e:.2g}" if e is not None else "")


def summary_lines(doc: dict) -> list[str]:
    """A short human summary of a document (for the CLI)."""
    s = doc["samples"]
    units = doc["actuated_units"]
    act = ", ".join(
        f"{n}={v:.6g} {u}" for n, v, u in zip(doc["actuated"], doc["kappa_min_actuated"], units, strict=False)
    )
    L = doc.get("length_m")
    rows = doc["rows"] + (f" (rotational rows times L = {L:.6g} m)" if L is not None else "")
    lines = [
        f"{doc['robot']}: {doc['frame']} in {doc['reference']}, rows {rows}, grid "
        f"{'x'.join(map(str, doc['grid']['shape']))}: {s['solved']} of {s['total']} samples closed, "
        f"{s['boundary']} at the workspace boundary, {s['unreached']} unreached",
    ]
    s_info = doc["samples"]
    if len(doc["pieces"]) > 1 or s_info.get("restarts") or s_info.get("crossings_refused") or "coarse" in doc["search"]:
        lines.append(f"search: {doc['search']}")
    w = doc["workspace"]
    how = f"task-space occupancy, cells {w['cell_m']:.2g} m" if w.get("cell_m") is not None else ""
    if w.get("jacobian_integral_m2") is not None:
        how += f"; |det J| integral {w['jacobian_integral_m2']:.6g}"
    if doc["workspace_area_m2"] is not None:
        lines.append(f"workspace area {_pm(doc['workspace_area_m2'], doc['workspace_error_m2'])} m^2 ({how})")
    elif doc["workspace_volume_m3"] is not None:
        lines.append(f"workspace volume {_pm(doc['workspace_volume_m3'], doc['workspace_error_m3'])} m^3 ({how})")
    if len(doc["pieces"]) > 1:
        for i, p in enumerate(doc["pieces"][:10], start=1):
            m = next((v for k, v in p.items() if k.startswith("measure_")), None)
            e = next((v for k, v in p.items() if k.startswith("error_")), None)
            meas = f", measure {_pm(m, e)}" if m is not None else ""
            kap = f"{p['kappa_min']:.6g}" if p["kappa_min"] is not None else "none finite"
            lines.append(f"  piece {i}: {p['samples']} samples{meas}, best kappa {kap}")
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
