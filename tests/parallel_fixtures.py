"""Parallel robots of the tests' own, with their analytic models: a planar 3-RRR and a Delta.

Each robot is written as URDF text + a closure sidecar (community format) by a small
generator here, loaded with ``pkm.load``; the analytic inverse and forward kinematics
are written independently of pkm (plain numpy). Lengths in m, angles in rad.

API:

- :func:`rrr3_robot` (``RRR3``): planar 3-RRR, three actuated base revolutes
  ``m1, m2, m3``; task: the platform frame ``platform`` (x, y, phi = rz) in ``world``.
  :func:`rrr3_ik` (pose -> motor angles, per-leg working modes), :func:`rrr3_modes`,
  :func:`rrr3_pose` (read the pose off a configuration, independently of pkm's task code).
- :func:`delta_robot` (``Delta``): spatial Delta, three actuated revolutes ``m1, m2, m3``
  about horizontal tangential axes, forearms with a universal joint at the elbow and a
  ball (the '3d' closure) at the platform; the platform translates (three passive
  prismatic joints carry it). Motor angle convention: ``theta = 0`` arm horizontal and
  radial, ``theta < 0`` arm raised (elbow ``E = B + l1 (cos(theta) u - sin(theta) z)``); the
  platform hangs below the base in the robot's home mode.
  :func:`delta_ik` (platform centre -> motor angles), :func:`delta_fk` (motor angles ->
  platform centre, below or above the elbows).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

__all__ = [
    "RRR3",
    "Delta",
    "delta_fk",
    "delta_ik",
    "delta_robot",
    "delta_texts",
    "rrr3_ik",
    "rrr3_modes",
    "rrr3_pose",
    "rrr3_robot",
    "rrr3_texts",
]


def _f(v: float) -> str:
    return repr(float(v))


def _link(name: str) -> str:
    return (
        f'  <link name="{name}"><inertial><mass value="0.1"/><origin xyz="0 0 0"/>'
        f'<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1), limits=None) -> str:
    lim = ""
    if kind != "fixed":
        lim = (
            '<limit effort="10" velocity="2"/>'
            if limits is None
            else f'<limit lower="{_f(limits[0])}" upper="{_f(limits[1])}" effort="10" velocity="2"/>'
        )
    ax = f'<axis xyz="{" ".join(_f(v) for v in axis)}"/>' if kind != "fixed" else ""
    return (
        f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{" ".join(_f(v) for v in xyz)}" rpy="{" ".join(_f(v) for v in rpy)}"/>{ax}{lim}</joint>'
    )


def _robot(name: str, parts: list[str]) -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(parts) + "\n</robot>\n"


def _load(folder, name: str, urdf: str, side: dict):
    import pkm
    from pkm.errors import PkmWarning

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{name}.urdf"
    p.write_text(urdf, encoding="utf-8")
    (folder / f"{name}.closures.yaml").write_text(yaml.safe_dump(side, sort_keys=False), encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return pkm.load(p)


# -- planar 3-RRR -------------------------------------------------------------------
@dataclass(frozen=True)
class RRR3:
    """A planar 3-RRR: base joints A_i on a circle of radius ``base`` at angles
    ``alpha_i = 90 + 120 i`` deg, proximal links ``l1``, distal links ``l2``, platform
    joints C_i on a circle of radius ``platform`` at angles alpha_i in the platform frame."""

    base: float = 0.5
    l1: float = 0.35
    l2: float = 0.35
    platform: float = 0.15

    @property
    def alphas(self) -> np.ndarray:
        return np.pi / 2 + 2 * np.pi * np.arange(3) / 3

    def bases(self) -> np.ndarray:
        """A_i (3, 2), m."""
        a = self.alphas
        return self.base * np.stack([np.cos(a), np.sin(a)], -1)

    def attachments(self) -> np.ndarray:
        """c_i (3, 2) in the platform frame, m."""
        a = self.alphas
        return self.platform * np.stack([np.cos(a), np.sin(a)], -1)

    def platform_points(self, pose) -> np.ndarray:
        """C_i (3, 2) in the world for pose (x, y, phi)."""
        x, y, phi = pose
        c, s = math.cos(phi), math.sin(phi)
        R = np.array([[c, -s], [s, c]])
        return np.array([x, y]) + self.attachments() @ R.T


def rrr3_ik(pose, modes=(1, 1, 1), rrr: RRR3 = RRR3()) -> np.ndarray:
    """Motor angles (rad) placing the platform at pose (x m, y m, phi rad), leg i in
    working mode ``modes[i]`` (+1: the elbow B_i to the left of A_i -> C_i).

    Raises:
        ValueError: a platform joint out of reach of its leg.
    """
    A, C = rrr.bases(), rrr.platform_points(pose)
    out = []
    for i in range(3):
        d = C[i] - A[i]
        D = float(np.hypot(*d))
        c = (rrr.l1**2 + D * D - rrr.l2**2) / (2 * rrr.l1 * D)
        if not -1.0 <= c <= 1.0:
            raise ValueError(f"leg {i} cannot reach C = {C[i]}")
        out.append(math.atan2(d[1], d[0]) + modes[i] * math.acos(c))
    return np.array(out)


def rrr3_modes(theta, pose, rrr: RRR3 = RRR3()) -> tuple[int, ...]:
    """The working mode of each leg of a configuration (motor angles, pose)."""
    A, C = rrr.bases(), rrr.platform_points(pose)
    out = []
    for i in range(3):
        B = A[i] + rrr.l1 * np.array([math.cos(theta[i]), math.sin(theta[i])])
        d, e = C[i] - A[i], B - A[i]
        out.append(1 if d[0] * e[1] - d[1] * e[0] > 0 else -1)
    return tuple(out)


def rrr3_texts(rrr: RRR3 = RRR3(), home_pose=(0.0, 0.0, 0.0), modes=(1, 1, 1)) -> tuple[str, dict]:
    """URDF text and sidecar (with ``effector: platform`` and ``home:`` the motor
    angles of ``home_pose`` in ``modes``) of the 3-RRR."""
    A, c = rrr.bases(), rrr.attachments()
    lim = (-math.pi, math.pi)
    parts = [_link("base_link")]
    for i in range(3):
        k = i + 1
        parts += [
            _link(f"prox_{k}"),
            _link(f"dist_{k}"),
            _joint(f"m{k}", "revolute", "base_link", f"prox_{k}", (A[i][0], A[i][1], 0), limits=lim),
            _joint(f"e{k}", "revolute", f"prox_{k}", f"dist_{k}", (rrr.l1, 0, 0)),
        ]
        if k == 1:
            parts += [
                _link("platform_joint_link"),
                _link("platform"),
                _joint("c1", "revolute", "dist_1", "platform_joint_link", (rrr.l2, 0, 0)),
                # the platform frame: C_1 = P + c_1, same orientation as the joint's frame
                _joint("platform_mount", "fixed", "platform_joint_link", "platform", (-c[0][0], -c[0][1], 0)),
            ]
        else:
            parts += [_link(f"tip_{k}"), _joint(f"tip_{k}_joint", "fixed", f"dist_{k}", f"tip_{k}", (rrr.l2, 0, 0))]
    for k in (2, 3):
        parts += [
            _link(f"att_{k}"),
            _joint(f"att_{k}_joint", "fixed", "platform", f"att_{k}", (c[k - 1][0], c[k - 1][1], 0)),
        ]
    home = [float((v + math.pi) % (2 * math.pi) - math.pi) for v in rrr3_ik(home_pose, modes, rrr)]
    side = {
        "closed_loop": [["tip_2", "att_2"], ["tip_3", "att_3"]],
        "type": ["3d", "3d"],
        "name_mot": ["m1", "m2", "m3"],
        "effector": "platform",
        "home": home,
    }
    return _robot("rrr3", parts), side


def rrr3_robot(folder, rrr: RRR3 = RRR3(), home_pose=(0.0, 0.0, 0.0), modes=(1, 1, 1)):
    """The 3-RRR written into ``folder`` and loaded by ``pkm.load`` (home: ``home_pose``)."""
    urdf, side = rrr3_texts(rrr, home_pose, modes)
    return _load(folder, "rrr3", urdf, side)


def rrr3_pose(robot, q) -> np.ndarray:
    """(x, y, phi) of the platform frame read off q with Pinocchio's placements alone."""
    import pinocchio as pin

    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q, float))
    M = data.oMf[robot.model.getFrameId("platform")]
    return np.array([M.translation[0], M.translation[1], math.atan2(M.rotation[1, 0], M.rotation[0, 0])])


# -- Delta --------------------------------------------------------------------------
@dataclass(frozen=True)
class Delta:
    """A Delta: motors at radius ``base`` at angles 0, 120, 240 deg, arms ``l1``,
    forearms ``l2``, platform joints at radius ``platform``."""

    base: float = 0.2
    l1: float = 0.3
    l2: float = 0.6
    platform: float = 0.05

    @property
    def alphas(self) -> np.ndarray:
        return 2 * np.pi * np.arange(3) / 3

    def radial(self, i: int) -> np.ndarray:
        a = self.alphas[i]
        return np.array([math.cos(a), math.sin(a), 0.0])

    def elbows(self, theta) -> np.ndarray:
        """E_i (3, 3), m."""
        z = np.array([0.0, 0.0, 1.0])
        return np.array(
            [
                self.base * self.radial(i) + self.l1 * (math.cos(theta[i]) * self.radial(i) - math.sin(theta[i]) * z)
                for i in range(3)
            ]
        )


def delta_ik(p, delta: Delta = Delta(), mode: int = -1) -> np.ndarray:
    """Motor angles (rad) placing the platform centre at p (m); ``mode = -1`` the
    robot's home mode (elbows out).

    Raises:
        ValueError: p out of reach of a leg.
    """
    p = np.asarray(p, float)
    out = []
    for i in range(3):
        u = delta.radial(i)
        D = p - (delta.base - delta.platform) * u
        a, b = float(D @ u), -float(D[2])
        K = (delta.l1**2 + float(D @ D) - delta.l2**2) / (2 * delta.l1)
        n = math.hypot(a, b)
        if not abs(K) <= n:
            raise ValueError(f"leg {i} cannot reach p = {p}")
        out.append(math.atan2(b, a) + mode * math.acos(K / n))
    return np.array(out)


def delta_fk(theta, delta: Delta = Delta(), below: bool = True) -> np.ndarray:
    """Platform centre (m) for motor angles theta (rad): the intersection of the three
    spheres of radius l2 about E_i - platform u_i, the lower one (``below``) or the upper.

    Raises:
        ValueError: the spheres do not meet.
    """
    S = delta.elbows(theta) - delta.platform * np.array([delta.radial(i) for i in range(3)])
    p1, p2, p3 = S
    ex = (p2 - p1) / np.linalg.norm(p2 - p1)
    i = float(ex @ (p3 - p1))
    ey = p3 - p1 - i * ex
    ey /= np.linalg.norm(ey)
    ez = np.cross(ex, ey)
    d = float(np.linalg.norm(p2 - p1))
    j = float(ey @ (p3 - p1))
    r = delta.l2
    x = d / 2
    y = (i * i + j * j) / (2 * j) - i * x / j
    h2 = r * r - x * x - y * y
    if h2 < 0:
        raise ValueError("the forearms' spheres do not meet")
    a = p1 + x * ex + y * ey + math.sqrt(h2) * ez
    b = p1 + x * ex + y * ey - math.sqrt(h2) * ez
    lo, hi = (a, b) if a[2] < b[2] else (b, a)
    return lo if below else hi


def delta_texts(delta: Delta = Delta(), limits=(-2.0, 2.0)) -> tuple[str, dict]:
    """URDF text and sidecar (``effector: platform``) of the Delta."""
    # the neutral configuration is closed at home (motors 0, platform below): the
    # platform's slides start at its home height, the forearms point at it
    reach = delta.base + delta.l1 - delta.platform
    z0 = -math.sqrt(delta.l2**2 - reach**2)
    beta = math.atan2(-z0, -reach)  # forearm direction (cos b, 0, -sin b) in the arm's frame
    parts = [_link("base_link"), _link("carriage_x"), _link("carriage_y"), _link("platform")]
    parts += [
        _joint("px", "prismatic", "base_link", "carriage_x", axis=(1, 0, 0)),
        _joint("py", "prismatic", "carriage_x", "carriage_y", axis=(0, 1, 0)),
        _joint("pz", "prismatic", "carriage_y", "platform", (0, 0, z0), axis=(0, 0, 1)),
    ]
    for i in range(3):
        k, a = i + 1, float(delta.alphas[i])
        b = delta.base * delta.radial(i)
        parts += [
            _link(f"arm_{k}"),
            _link(f"cross_{k}"),
            _link(f"forearm_{k}"),
            _link(f"tip_{k}"),
            _link(f"att_{k}"),
            # joint frame: x radial, y tangential (the motor axis), z up
            _joint(f"m{k}", "revolute", "base_link", f"arm_{k}", tuple(b), (0, 0, a), (0, 1, 0), limits),
            _joint(f"u{k}a", "revolute", f"arm_{k}", f"cross_{k}", (delta.l1, 0, 0), (0, beta, 0), (0, 1, 0)),
            _joint(f"u{k}b", "revolute", f"cross_{k}", f"forearm_{k}", axis=(0, 0, 1)),
            _joint(f"tip_{k}_joint", "fixed", f"forearm_{k}", f"tip_{k}", (delta.l2, 0, 0)),
            _joint(f"att_{k}_joint", "fixed", "platform", f"att_{k}", tuple(delta.platform * delta.radial(i))),
        ]
    side = {
        "closed_loop": [[f"tip_{k}", f"att_{k}"] for k in (1, 2, 3)],
        "type": ["3d"] * 3,
        "name_mot": ["m1", "m2", "m3"],
        "effector": "platform",
    }
    return _robot("delta", parts), side


def delta_robot(folder, delta: Delta = Delta(), limits=(-2.0, 2.0)):
    """The Delta written into ``folder`` and loaded by ``pkm.load`` (home: motors at 0)."""
    urdf, side = delta_texts(delta, limits)
    return _load(folder, "delta", urdf, side)
