"""Robots of the tool tests (viewer, MJCF export, planner), written by the tests as URDF text + sidecar.

Their links carry shapes but no material (the viewer gives them its default colours).
Numbers in m and rad.

- ``delta``: a Delta of three R-U-U legs meeting at one point (a point effector): base
  joints ``q1..q3`` (actuated) at radius R on axes tangent to the base circle, upper arms
  ``la``, a universal joint at each elbow (``e<i>a`` about the base axis, then ``e<i>b``),
  forearms ``lb`` ending at ``effector`` (leg 1), ``tip_2``, ``tip_3``; the sidecar closes
  effector = tip_2 and effector = tip_3 ('3d'). At q = 0 the loop is closed (the elbows'
  origins point the forearms at P0 = (0, 0, -h), h = sqrt(lb^2 - (R + la)^2)). Analytic
  model: :func:`delta_forward`, :func:`delta_jacobian`.
- ``rrr3``: a planar 3-RRR: base joints ``q1..q3`` (actuated) at radius Rb, proximal and
  distal links ``l``, the platform on leg 1's last revolute, its attachment points
  ``att_2``, ``att_3`` closed to the tips of legs 2 and 3 ('3d'); closed at q = 0 with the
  platform frame ``effector`` at the origin, axes along the world's.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

__all__ = ["DELTA", "RRR3", "delta", "delta_forward", "delta_jacobian", "rrr3", "write"]

#: Delta dimensions, m: base radius R, upper arm la, forearm lb
DELTA = {"R": 0.2, "la": 0.2, "lb": 0.45}
#: 3-RRR dimensions, m: base radius Rb, platform radius rp, link length l
RRR3 = {"Rb": 0.4, "rp": 0.1, "l": 0.25}


def _f(*v: float) -> str:
    return " ".join(repr(float(x)) for x in v)


def _link(name: str, visual: str = "", mass: float = 0.1) -> str:
    inertia = (
        f'<inertial><mass value="{mass!r}"/><origin xyz="0 0 0"/>'
        '<inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    return f'  <link name="{name}">{inertia}{visual}</link>'


def _box(xyz, size, rpy=(0, 0, 0)) -> str:
    return f'<visual><origin xyz="{_f(*xyz)}" rpy="{_f(*rpy)}"/><geometry><box size="{_f(*size)}"/></geometry></visual>'


def _cyl(xyz, r, length, rpy=(0, 0, 0)) -> str:
    return (
        f'<visual><origin xyz="{_f(*xyz)}" rpy="{_f(*rpy)}"/><geometry>'
        f'<cylinder radius="{r!r}" length="{length!r}"/></geometry></visual>'
    )


def _sphere(r) -> str:
    return f'<visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="{r!r}"/></geometry></visual>'


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1), limits=None, vel=2.0) -> str:
    s = f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    s += f'<origin xyz="{_f(*xyz)}" rpy="{_f(*rpy)}"/>'
    if kind != "fixed":
        s += f'<axis xyz="{_f(*axis)}"/>'
        if limits is None:
            s += f'<limit effort="10" velocity="{vel!r}"/>'
        else:
            s += f'<limit lower="{limits[0]!r}" upper="{limits[1]!r}" effort="10" velocity="{vel!r}"/>'
    return s + "</joint>"


def _robot(name: str, parts: list[str]) -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(parts) + "\n</robot>\n"


def _delta_angles() -> list[float]:
    return [0.0, 2 * math.pi / 3, 4 * math.pi / 3]


def delta(R: float = DELTA["R"], la: float = DELTA["la"], lb: float = DELTA["lb"]) -> tuple[str, str]:
    """URDF and sidecar (YAML) of the Delta."""
    h = math.sqrt(lb * lb - (R + la) ** 2)
    theta0 = math.atan2(h, -(R + la))  # Ry(theta0) x = (cos, 0, -sin) points the forearm at P0
    parts = [_link("base_link", _cyl((0, 0, 0.02), R + 0.06, 0.02))]
    for i, phi in enumerate(_delta_angles(), start=1):
        tip = "effector" if i == 1 else f"tip_{i}"
        parts += [
            _link(f"arm_{i}", _box((la / 2, 0, 0), (la, 0.03, 0.03))),
            _link(f"knuckle_{i}", _sphere(0.02), mass=0.01),
            _link(f"forearm_{i}", _cyl((lb / 2, 0, 0), 0.008, lb, (0, math.pi / 2, 0))),
            _link(tip, _sphere(0.03) if i == 1 else ""),
            _joint(
                f"q{i}",
                "revolute",
                "base_link",
                f"arm_{i}",
                (R * math.cos(phi), R * math.sin(phi), 0),
                (0, 0, phi),
                (0, 1, 0),
                (-1.2, 1.5),
            ),
            _joint(f"e{i}a", "revolute", f"arm_{i}", f"knuckle_{i}", (la, 0, 0), (0, theta0, 0), (0, 1, 0), vel=10.0),
            _joint(f"e{i}b", "revolute", f"knuckle_{i}", f"forearm_{i}", axis=(0, 0, 1), vel=10.0),
            _joint(f"{tip}_joint", "fixed", f"forearm_{i}", tip, (lb, 0, 0)),
        ]
    side = {
        "closed_loop": [["effector", "tip_2"], ["effector", "tip_3"]],
        "type": ["3d", "3d"],
        "name_mot": ["q1", "q2", "q3"],
    }
    return _robot("delta", parts), yaml.safe_dump(side, sort_keys=False)


def _delta_elbows(q, R, la):
    out, d = [], []
    for qi, phi in zip(q, _delta_angles(), strict=True):
        u = np.array([math.cos(phi), math.sin(phi), 0.0])
        z = np.array([0.0, 0.0, 1.0])
        out.append(R * u + la * (math.cos(qi) * u - math.sin(qi) * z))
        d.append(la * (-math.sin(qi) * u - math.cos(qi) * z))
    return np.array(out), np.array(d)


def delta_forward(q, R: float = DELTA["R"], la: float = DELTA["la"], lb: float = DELTA["lb"]) -> np.ndarray:
    """Effector point P (m) of the Delta at base angles q (rad): the lower intersection of the
    three spheres of radius lb about the elbows (trilateration)."""
    E, _ = _delta_elbows(q, R, la)
    # |P - E_i|^2 = lb^2: subtracting the first gives two linear equations, P = P1 + t n
    A = 2 * (E[1:] - E[0])
    b = (E[1:] ** 2).sum(1) - (E[0] ** 2).sum()
    n = np.cross(A[0], A[1])
    P1 = np.linalg.lstsq(A, b, rcond=None)[0]  # minimum-norm point of the line
    w = P1 - E[0]
    a2, a1, a0 = n @ n, 2 * n @ w, w @ w - lb * lb
    disc = a1 * a1 - 4 * a2 * a0
    ts = [(-a1 + s * math.sqrt(disc)) / (2 * a2) for s in (1, -1)]
    cands = [P1 + t * n for t in ts]
    return min(cands, key=lambda p: p[2])


def delta_jacobian(q, R: float = DELTA["R"], la: float = DELTA["la"], lb: float = DELTA["lb"]) -> np.ndarray:
    """dP/dq (3x3, m/rad) from |P - E_i|^2 = lb^2: A Pdot = B qdot, A rows (P - E_i)^T,
    B = diag((P - E_i) . dE_i/dq_i)."""
    P = delta_forward(q, R, la, lb)
    E, dE = _delta_elbows(q, R, la)
    A = P - E
    B = np.diag([(P - E[i]) @ dE[i] for i in range(3)])
    return np.linalg.solve(A, B)


def rrr3(Rb: float = RRR3["Rb"], rp: float = RRR3["rp"], l: float = RRR3["l"]) -> tuple[str, str]:  # noqa: E741
    """URDF and sidecar (YAML) of the planar 3-RRR."""
    half = (Rb - rp) / 2
    h = math.sqrt(l * l - half * half)
    a_prox = math.atan2(h, -half)  # proximal direction from the base joint, relative to u_i
    a_dist = math.atan2(-h, -half)  # distal direction, relative to u_i
    phis = [math.pi / 2, math.pi / 2 + 2 * math.pi / 3, math.pi / 2 + 4 * math.pi / 3]
    parts = [_link("base_link", _cyl((0, 0, -0.03), Rb + 0.05, 0.02))]
    for i, phi in enumerate(phis, start=1):
        parts += [
            _link(f"prox_{i}", _box((l / 2, 0, 0.0), (l, 0.03, 0.02))),
            _link(f"dist_{i}", _box((l / 2, 0, 0.03), (l, 0.03, 0.02))),
            _joint(
                f"q{i}",
                "revolute",
                "base_link",
                f"prox_{i}",
                (Rb * math.cos(phi), Rb * math.sin(phi), 0),
                (0, 0, phi + a_prox),
                limits=(-math.pi, math.pi),
            ),
            _joint(f"b{i}", "revolute", f"prox_{i}", f"dist_{i}", (l, 0, 0), (0, 0, a_dist - a_prox), vel=10.0),
        ]
        if i == 1:
            world_dist = phi + a_dist
            parts += [
                _link("platform", mass=0.2),
                _joint("c1", "revolute", "dist_1", "platform", (l, 0, 0), (0, 0, -world_dist), vel=10.0),
                _link("effector", _cyl((0, 0, 0.06), rp, 0.02)),
                _joint(
                    "effector_joint", "fixed", "platform", "effector", (-rp * math.cos(phi), -rp * math.sin(phi), 0)
                ),
            ]
        else:
            u1 = np.array([math.cos(phis[0]), math.sin(phis[0])])
            ui = np.array([math.cos(phi), math.sin(phi)])
            d = rp * (ui - u1)
            parts += [
                _link(f"tip_{i}", mass=0.01),
                _joint(f"tip_{i}_joint", "fixed", f"dist_{i}", f"tip_{i}", (l, 0, 0)),
                _link(f"att_{i}", mass=0.01),
                _joint(f"att_{i}_joint", "fixed", "platform", f"att_{i}", (float(d[0]), float(d[1]), 0)),
            ]
    side = {
        "closed_loop": [["att_2", "tip_2"], ["att_3", "tip_3"]],
        "type": ["3d", "3d"],
        "name_mot": ["q1", "q2", "q3"],
    }
    return _robot("rrr3", parts), yaml.safe_dump(side, sort_keys=False)


def write(folder, name: str, texts: tuple[str, str]) -> Path:
    """Write ``<name>.urdf`` and ``<name>.closures.yaml`` into ``folder``; returns the URDF's path."""
    folder = Path(folder)
    (folder / f"{name}.urdf").write_text(texts[0])
    (folder / f"{name}.closures.yaml").write_text(texts[1])
    return folder / f"{name}.urdf"
