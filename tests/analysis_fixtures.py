"""Robots of the analysis tests, each with an analytic model written here (independent of pkm).

URDF text and sidecars generated in the test (plain URDF: joints written without
lower/upper have no limits; the analysis is given sampling bounds). Numbers in m and rad.

- ``ThreeRRR``: a planar 3-RRR (three actuated base revolutes, elbows, platform
  revolutes), platform pose (x, y, phi); analytic inverse kinematics per leg (circle
  intersection, elbow sign) and det A of the velocity equation A t_dot = B theta_dot.
- ``Delta``: a spatial Delta with ball-jointed forearms (three revolutes per ball) and a
  point platform (the platform radius folded into the base radius), '3d' closures;
  analytic inverse kinematics per leg.
- ``FarFiveBar``: a five-bar whose motors sit 2.83 m apart with unit links and limits
  +-6.3 rad: the grid centre (both arms along +x) does not close.
- ``Arm2R``: an open 2R arm (no closure), q1 a full turn, q2 in [m, pi - m]: its tip
  sweeps an annulus of exact area 2 pi l1 l2 2 cos(m) (one elbow mode, one-to-one), whose
  curved edges the actuated grid's faces cut by straight chords.
- ``SliderFiveBar``: two sliders on parallel rails (y = 0 and y = H) carrying links l1,
  l2 that meet at the tool; a parallel singularity (links collinear) inside the +-3 m
  slider box; its exact area by a one-dimensional integral over y of unions of intervals.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from tests.closed_fixtures import _joint, _link, _robot

__all__ = ["Arm2R", "Delta", "FarFiveBar", "SliderFiveBar", "ThreeRRR", "load"]


def load(folder: Path, name: str, urdf: str, side: dict):
    """Write ``name.urdf`` and its sidecar into folder and load it (idle-motion warnings silenced)."""
    import pkm
    from pkm.errors import PkmWarning

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{name}.urdf"
    p.write_text(urdf, encoding="utf-8")
    (folder / f"{name}.closures.yaml").write_text(yaml.safe_dump(side), encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return pkm.load(p)


def _set(robot, values: dict) -> np.ndarray:
    q = np.zeros(robot.model.nq)
    for name, v in values.items():
        q[robot.model.joints[robot.model.getJointId(name)].idx_q] = v
    return q


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _rot2(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class ThreeRRR:
    """Planar 3-RRR: base radius rb, platform radius rp, proximal l1, distal l2 (m)."""

    rb: float = 1.0
    rp: float = 0.25
    l1: float = 0.6
    l2: float = 0.6

    name = "three_rrr"

    def angles(self) -> np.ndarray:
        """Directions of the base and platform points (rad)."""
        return np.pi / 2 + 2 * np.pi / 3 * np.arange(3)

    def base(self) -> np.ndarray:
        b = self.angles()
        return self.rb * np.stack([np.cos(b), np.sin(b)], -1)

    def plat(self) -> np.ndarray:
        b = self.angles()
        return self.rp * np.stack([np.cos(b), np.sin(b)], -1)

    def urdf(self) -> tuple[str, dict]:
        """URDF text and sidecar: leg 1 carries the platform, legs 2, 3 close on it ('3d')."""
        B, p = self.base(), self.plat()
        parts = [_link("base_link"), _link("platform"), _link("tool")]
        for i in range(3):
            n = i + 1
            parts += [_link(f"prox_{n}"), _link(f"dist_{n}")]
            parts.append(_joint(f"a{n}", "revolute", "base_link", f"prox_{n}", (B[i, 0], B[i, 1], 0)))
            parts.append(_joint(f"e{n}", "revolute", f"prox_{n}", f"dist_{n}", (self.l1, 0, 0)))
        parts.append(_joint("p1", "revolute", "dist_1", "platform", (self.l2, 0, 0)))
        c = -p[0]
        parts.append(_joint("tool_joint", "fixed", "platform", "tool", (c[0], c[1], 0)))
        side = {"closed_loop": [], "type": [], "name_mot": ["a1", "a2", "a3"]}
        for i in (1, 2):
            n = i + 1
            parts.append(_link(f"tip_{n}"))
            parts.append(_link(f"att_{n}"))
            parts.append(_joint(f"tip_{n}_joint", "fixed", f"dist_{n}", f"tip_{n}", (self.l2, 0, 0)))
            o = p[i] - p[0]
            parts.append(_joint(f"att_{n}_joint", "fixed", "platform", f"att_{n}", (o[0], o[1], 0)))
            side["closed_loop"].append([f"tip_{n}", f"att_{n}"])
            side["type"].append("3d")
        return _robot(self.name, parts), side

    def legs(self, x, y, phi, sign=(1, 1, 1)):
        """Inverse kinematics: actuated angles (..., 3) in elbow signs ``sign``, nan where a leg cannot reach;
        also the platform points P (..., 3, 2) and elbows E (..., 3, 2)."""
        x, y, phi = np.broadcast_arrays(*(np.asarray(v, float) for v in (x, y, phi)))
        c, s = np.cos(phi), np.sin(phi)
        B, p = self.base(), self.plat()
        th, Ps, Es = [], [], []
        for i in range(3):
            Px = x + c * p[i, 0] - s * p[i, 1]
            Py = y + s * p[i, 0] + c * p[i, 1]
            Dx, Dy = Px - B[i, 0], Py - B[i, 1]
            rho = np.hypot(Dx, Dy)
            with np.errstate(invalid="ignore", divide="ignore"):
                cosg = (self.l1**2 + rho**2 - self.l2**2) / (2 * self.l1 * rho)
                t = np.arctan2(Dy, Dx) + sign[i] * np.arccos(cosg)
            t = np.where(np.abs(cosg) <= 1, t, np.nan)
            th.append(t)
            Ps.append(np.stack([Px, Py], -1))
            Es.append(np.stack([B[i, 0] + self.l1 * np.cos(t), B[i, 1] + self.l1 * np.sin(t)], -1))
        return np.stack(th, -1), np.stack(Ps, -2), np.stack(Es, -2)

    def det_A(self, x, y, phi, theta) -> np.ndarray:
        """det A of A (x, y, phi)_dot = B theta_dot (rows (P_i - E_i)^T [I, d(R p_i)/dphi])."""
        p = self.plat()
        B = self.base()
        rows = []
        for i in range(3):
            R = _rot2(phi)
            P = np.array([x, y]) + R @ p[i]
            E = B[i] + self.l1 * np.array([math.cos(theta[i]), math.sin(theta[i])])
            dR = np.array([[-math.sin(phi), -math.cos(phi)], [math.cos(phi), -math.sin(phi)]]) @ p[i]
            u = P - E
            rows.append([u[0], u[1], u @ dR])
        return float(np.linalg.det(np.array(rows)))

    def configuration(self, robot, x, y, phi, sign=(1, 1, 1)) -> np.ndarray:
        """The closed configuration of pose (x, y, phi) in elbow signs ``sign``, joint values by name."""
        th, P, E = self.legs(x, y, phi, sign)
        vals = {}
        for i in range(3):
            d = P[i] - E[i]
            e = math.atan2(d[1], d[0]) - th[i]
            vals[f"a{i + 1}"] = float(th[i])
            vals[f"e{i + 1}"] = float(_wrap(e))
        vals["p1"] = float(_wrap(phi - th[0] - vals["e1"]))
        return _set(robot, vals)


@dataclass(frozen=True)
class Delta:
    """Delta: base radius R (motor pivots, platform radius folded in), upper arm la, forearm lb (m)."""

    R: float = 0.2
    la: float = 0.3
    lb: float = 0.7
    home_z: float = -0.6

    name = "delta"

    def betas(self) -> np.ndarray:
        return 2 * np.pi / 3 * np.arange(3)

    def legs(self, P, sign: int = -1):
        """Inverse kinematics: motor angles (..., 3) (positive down), nan where a leg cannot reach."""
        P = np.asarray(P, float)
        out = []
        for b in self.betas():
            c, s = math.cos(b), math.sin(b)
            px = c * P[..., 0] + s * P[..., 1] - self.R
            py = -s * P[..., 0] + c * P[..., 1]
            pz = P[..., 2]
            K = (px**2 + py**2 + pz**2 + self.la**2 - self.lb**2) / (2 * self.la)
            rho = np.hypot(px, pz)
            psi = np.arctan2(-pz, px)
            with np.errstate(invalid="ignore", divide="ignore"):
                r = K / rho
                t = psi + sign * np.arccos(r)
            out.append(np.where(np.abs(r) <= 1, _wrap(t), np.nan))
        return np.stack(out, -1)

    def elbows(self, theta) -> np.ndarray:
        th = np.asarray(theta, float)
        E = []
        for i, b in enumerate(self.betas()):
            u = np.array([math.cos(b), math.sin(b), 0.0])
            E.append(
                self.R * u + self.la * (np.cos(th[..., i])[..., None] * u - np.sin(th[..., i])[..., None] * [0, 0, 1])
            )
        return np.stack(E, -2)

    def below(self, P, theta) -> np.ndarray:
        """True where P lies below the plane of the three elbows (the assembly mode analysed)."""
        E = self.elbows(theta)
        n = np.cross(E[..., 1, :] - E[..., 0, :], E[..., 2, :] - E[..., 0, :])
        n = n * np.sign(n[..., 2:3])
        return np.einsum("...i,...i->...", np.asarray(P) - E[..., 0, :], n) < 0

    def home(self) -> tuple[np.ndarray, np.ndarray]:
        P = np.array([0.0, 0.0, self.home_z])
        return P, self.legs(P)

    def urdf(self) -> tuple[str, dict]:
        """URDF text and sidecar: ball = three revolutes (x, y, z) whose zero points the forearm at home."""
        P, th = self.home()
        E = self.elbows(th)
        parts = [_link("base_link")]
        side = {"closed_loop": [], "type": [], "name_mot": ["m1", "m2", "m3"]}
        for i, b in enumerate(self.betas()):
            n = i + 1
            u = np.array([math.cos(b), math.sin(b), 0.0])
            w = (P - E[i]) / self.lb  # home forearm direction (world)
            Rz = np.array([[math.cos(b), -math.sin(b), 0], [math.sin(b), math.cos(b), 0], [0, 0, 1]])
            t = th[i]
            Ry = np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]])
            wu = (Rz @ Ry).T @ w
            yaw, pitch = math.atan2(wu[1], wu[0]), -math.asin(max(-1.0, min(1.0, wu[2])))
            parts += [_link(f"upper_{n}"), _link(f"bx_{n}"), _link(f"by_{n}"), _link(f"fore_{n}"), _link(f"tip_{n}")]
            parts.append(
                _joint(f"m{n}", "revolute", "base_link", f"upper_{n}", tuple(self.R * u), (0, 0, b), (0, 1, 0))
            )
            parts.append(
                _joint(f"sx{n}", "revolute", f"upper_{n}", f"bx_{n}", (self.la, 0, 0), (0, pitch, yaw), (1, 0, 0))
            )
            parts.append(_joint(f"sy{n}", "revolute", f"bx_{n}", f"by_{n}", axis=(0, 1, 0)))
            parts.append(_joint(f"sz{n}", "revolute", f"by_{n}", f"fore_{n}", axis=(0, 0, 1)))
            parts.append(_joint(f"tip_{n}_joint", "fixed", f"fore_{n}", f"tip_{n}", (self.lb, 0, 0)))
        for n in (2, 3):
            side["closed_loop"].append(["tip_1", f"tip_{n}"])
            side["type"].append("3d")
        return _robot(self.name, parts), side

    def seed(self, robot) -> np.ndarray:
        """The home configuration (ball angles zero by construction)."""
        _, th = self.home()
        return _set(robot, {f"m{i + 1}": float(th[i]) for i in range(3)})


@dataclass(frozen=True)
class FarFiveBar:
    """Five-bar, motors at (+-d/2, 0), unit links, motor limits +-6.3 rad."""

    d: float = 2.83
    link: float = 1.0

    name = "far_fivebar"

    def urdf(self) -> tuple[str, dict]:
        parts = [_link("base_link")]
        for i, x in ((1, -self.d / 2), (2, self.d / 2)):
            tip = "tool" if i == 1 else "tip_2"
            parts += [_link(f"prox_{i}"), _link(f"dist_{i}"), _link(tip)]
            parts.append(_joint(f"q{i}", "revolute", "base_link", f"prox_{i}", (x, 0, 0), limits=(-6.3, 6.3)))
            parts.append(_joint(f"p{i}", "revolute", f"prox_{i}", f"dist_{i}", (self.link, 0, 0)))
            parts.append(_joint(f"joint_{tip}", "fixed", f"dist_{i}", tip, (self.link, 0, 0)))
        side = {"closed_loop": [["tool", "tip_2"]], "type": ["3d"], "name_mot": ["q1", "q2"]}
        return _robot(self.name, parts), side

    def lens_area(self) -> float:
        """Area (m^2) of the points within 2 l of both motors (every reachable tool point)."""
        r, d = 2 * self.link, self.d
        return 2 * r * r * math.acos(d / (2 * r)) - d / 2 * math.sqrt(4 * r * r - d * d)


@dataclass(frozen=True)
class SliderFiveBar:
    """Sliders along x on rails y = 0 and y = H (+-S m), links l1, l2 meeting at the tool."""

    H: float = 0.5
    l1: float = 0.8
    l2: float = 0.8
    S: float = 3.0

    name = "slider_fivebar"

    def urdf(self) -> tuple[str, dict]:
        parts = [_link("base_link")]
        for i, (y, ln) in enumerate(((0.0, self.l1), (self.H, self.l2)), start=1):
            tip = "tool" if i == 1 else "tip_2"
            parts += [_link(f"car_{i}"), _link(f"link_{i}"), _link(tip)]
            parts.append(
                _joint(
                    f"s{i}", "prismatic", "base_link", f"car_{i}", (0, y, 0), axis=(1, 0, 0), limits=(-self.S, self.S)
                )
            )
            parts.append(_joint(f"r{i}", "revolute", f"car_{i}", f"link_{i}"))
            parts.append(_joint(f"joint_{tip}", "fixed", f"link_{i}", tip, (ln, 0, 0)))
        side = {"closed_loop": [["tool", "tip_2"]], "type": ["3d"], "name_mot": ["s1", "s2"]}
        return _robot(self.name, parts), side

    def mode(self, s1, s2, P) -> int:
        """Assembly mode: sign of (E2 - E1) x (P - E1)."""
        e1, e2 = np.array([s1, 0.0]), np.array([s2, self.H])
        u, v = e2 - e1, np.asarray(P)[:2] - e1
        return int(np.sign(u[0] * v[1] - u[1] * v[0]))

    def configuration(self, robot, s1, s2, mode: int) -> np.ndarray:
        e1, e2 = np.array([s1, 0.0]), np.array([s2, self.H])
        u = e2 - e1
        dd = float(np.linalg.norm(u))
        a = (self.l1**2 - self.l2**2 + dd * dd) / (2 * dd)
        h = math.sqrt(self.l1**2 - a * a)
        n = np.array([-u[1], u[0]]) / dd
        P = e1 + a * u / dd + mode * h * n
        return _set(
            robot,
            {
                "s1": s1,
                "s2": s2,
                "r1": math.atan2(P[1] - e1[1], P[0] - e1[0]),
                "r2": math.atan2(P[1] - e2[1], P[0] - e2[0]),
            },
        )

    def area(self, mode: int, n: int = 200_001) -> float:
        """Exact area (m^2) of the tool points reached in ``mode`` with both sliders in [-S, S].

        For a tool height y, slider i sits at x - sigma_i c_i (c_1 = sqrt(l1^2 - y^2),
        c_2 = sqrt(l2^2 - (y - H)^2), sigma_i = +-1); the mode of such a pose is
        sign((sigma_1 c_1 - sigma_2 c_2) y - H sigma_1 c_1), whatever x; x ranges over the
        intersection of the two slider intervals. The length of the union over the sign
        pairs of that mode is integrated over y (midpoint rule, n points).
        """
        lo, hi = max(-self.l1, self.H - self.l2), min(self.l1, self.H + self.l2)
        ys = lo + (hi - lo) * (np.arange(n) + 0.5) / n
        total = 0.0
        S = self.S
        for y in ys:
            c1 = math.sqrt(max(self.l1**2 - y * y, 0.0))
            c2 = math.sqrt(max(self.l2**2 - (y - self.H) ** 2, 0.0))
            iv = []
            for s1 in (1, -1):
                for s2 in (1, -1):
                    m = (s1 * c1 - s2 * c2) * y - self.H * s1 * c1
                    if np.sign(m) != mode:
                        continue
                    a = max(-S + s1 * c1, -S + s2 * c2)
                    b = min(S + s1 * c1, S + s2 * c2)
                    if b > a:
                        iv.append((a, b))
            iv.sort()
            length, end = 0.0, -math.inf
            for a, b in iv:
                if b <= end:
                    continue
                length += b - max(a, end)
                end = b
            total += length
        return total * (hi - lo) / n


@dataclass(frozen=True)
class Arm2R:
    """Open 2R arm in the xy plane: q1 in [-pi, pi], q2 in [margin, pi - margin], links l1, l2 (m)."""

    l1: float = 1.0
    l2: float = 0.5
    margin: float = 0.2

    name = "arm2r"

    def urdf(self) -> str:
        parts = [_link("base"), _link("a"), _link("b"), _link("tip")]
        parts.append(_joint("q1", "revolute", "base", "a", limits=(-math.pi, math.pi)))
        parts.append(_joint("q2", "revolute", "a", "b", (self.l1, 0, 0), limits=(self.margin, math.pi - self.margin)))
        parts.append(_joint("fix", "fixed", "b", "tip", (self.l2, 0, 0)))
        return _robot(self.name, parts)

    def load(self, folder: Path):
        """Write the URDF (no sidecar: an open chain, both joints actuated) and load it."""
        import pkm

        p = Path(folder) / f"{self.name}.urdf"
        p.write_text(self.urdf(), encoding="utf-8")
        return pkm.load(p)

    def area(self) -> float:
        """Exact area (m^2) of the annulus swept by the tip: pi (r_max^2 - r_min^2), with
        r^2 = l1^2 + l2^2 + 2 l1 l2 cos(q2) at q2 = margin and pi - margin."""
        return 2 * math.pi * self.l1 * self.l2 * 2 * math.cos(self.margin)
