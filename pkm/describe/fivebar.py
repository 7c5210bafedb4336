"""A planar five-bar (2-RRR, rotary actuators): a second closed-loop asset with an analytic model.

Base joints at O1 = (-d/2, 0) and O2 = (d/2, 0) (world, m), actuated angles
q1, q2 (rad, from x0), proximal links l1, distal links l2 meeting at the tool
point P. Tree: base_link --q1--> prox_1 --p1--> dist_1 --fixed--> tool;
base_link --q2--> prox_2 --p2--> dist_2 --fixed--> tip_2; the sidecar closes
tool = tip_2 ('3d'). The passive elbow angles p1, p2 are measured from the
proximal link's direction.

Analytic: elbows E_i = O_i + l1 (cos q_i, sin q_i); P is a circle
intersection (two assembly modes, ``mode`` = sign of (E2 - E1) x (P - E1)), and
from |P - E_i|^2 = l2^2, ``A Pdot = B qdot`` with A rows (P - E_i)^T and
B = diag((P - E_i) . dE_i/dq_i), so J = A^-1 B.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import yaml

from pkm.describe.description import Description, Joint, Link, Shape
from pkm.errors import DesignError, UnreachableError

__all__ = ["FIVEBAR_NAME", "FiveBar", "fivebar_sidecar_text", "fivebar_urdf_text"]

FIVEBAR_NAME = "fivebar"


@dataclass(frozen=True)
class FiveBar:
    """Five-bar dimensions (m): base distance d, proximal l1, distal l2."""

    d: float = 0.5
    l1: float = 0.6
    l2: float = 0.8

    def __post_init__(self):
        for k in ("d", "l1", "l2"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise DesignError(f"five-bar {k} must be a positive length in m, got {v!r}")

    def bases(self) -> tuple[np.ndarray, np.ndarray]:
        """O1, O2 (m)."""
        return np.array([-self.d / 2, 0.0]), np.array([self.d / 2, 0.0])

    def elbows(self, q1: float, q2: float) -> tuple[np.ndarray, np.ndarray]:
        """E1, E2 (m) for actuated angles q1, q2 (rad)."""
        o1, o2 = self.bases()
        return o1 + self.l1 * np.array([math.cos(q1), math.sin(q1)]), o2 + self.l1 * np.array(
            [math.cos(q2), math.sin(q2)]
        )

    def forward(self, q1: float, q2: float, mode: int = +1) -> np.ndarray:
        """Tool point P (m) in assembly mode +1 or -1.

        Raises:
            UnreachableError: the distal circles do not meet.
        """
        e1, e2 = self.elbows(q1, q2)
        u = e2 - e1
        dist = float(np.linalg.norm(u))
        h2 = self.l2**2 - dist**2 / 4
        if dist == 0 or h2 < 0:
            raise UnreachableError(f"five-bar cannot close at q1={q1:.6g}, q2={q2:.6g} rad")
        u /= dist
        n = np.array([-u[1], u[0]])
        return (e1 + e2) / 2 + mode * math.sqrt(h2) * n

    def passive_angles(self, q1: float, q2: float, p: np.ndarray) -> tuple[float, float]:
        """Elbow angles p1, p2 (rad) placing the tool at P."""
        e1, e2 = self.elbows(q1, q2)
        a1 = math.atan2(p[1] - e1[1], p[0] - e1[0]) - q1
        a2 = math.atan2(p[1] - e2[1], p[0] - e2[0]) - q2
        wrap = lambda a: (a + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
        return wrap(a1), wrap(a2)

    def jacobian(self, q1: float, q2: float, p: np.ndarray) -> np.ndarray:
        """Analytic J = dP/dq (2x2, m/rad) at a closed configuration."""
        e1, e2 = self.elbows(q1, q2)
        de1 = self.l1 * np.array([-math.sin(q1), math.cos(q1)])
        de2 = self.l1 * np.array([-math.sin(q2), math.cos(q2)])
        A = np.array([p - e1, p - e2])
        B = np.diag([(p - e1) @ de1, (p - e2) @ de2])
        return np.linalg.solve(A, B)


def _bar(name, length, z, material, width=0.03):
    size = (length, width, 0.02)
    m = 2700.0 * size[0] * size[1] * size[2]
    inertia = (
        m * (size[1] ** 2 + size[2] ** 2) / 12,
        m * (size[0] ** 2 + size[2] ** 2) / 12,
        m * (size[0] ** 2 + size[1] ** 2) / 12,
    )
    return Link(name, (Shape("box", (length / 2, 0, z), (0, 0, 0), size, material),), (length / 2, 0, z), m, inertia)


def describe_fivebar(fb: FiveBar = FiveBar()) -> Description:
    """The five-bar as a :class:`pkm.describe.description.Description` (all frames at z = 0)."""
    lim = (-math.pi, math.pi, 10.0, 5.0)
    base_size = (fb.d + 0.2, 0.1, 0.04)
    mb = 7850.0 * base_size[0] * base_size[1] * base_size[2]
    el: list[Link | Joint] = [
        Link(
            "base_link",
            (Shape("box", (0, 0, -0.04), (0, 0, 0), base_size, "rail"),),
            (0, 0, -0.04),
            mb,
            (
                mb * (base_size[1] ** 2 + base_size[2] ** 2) / 12,
                mb * (base_size[0] ** 2 + base_size[2] ** 2) / 12,
                mb * (base_size[0] ** 2 + base_size[1] ** 2) / 12,
            ),
        )
    ]
    for i, x in ((1, -fb.d / 2), (2, fb.d / 2)):
        el.append(Joint(f"q{i}", "revolute", "base_link", f"prox_{i}", xyz=(x, 0, 0), axis=(0, 0, 1), limits=lim))
        el.append(_bar(f"prox_{i}", fb.l1, 0.02, "slider"))
        el.append(Joint(f"p{i}", "revolute", f"prox_{i}", f"dist_{i}", xyz=(fb.l1, 0, 0), axis=(0, 0, 1), limits=lim))
        el.append(_bar(f"dist_{i}", fb.l2, 0.05 if i == 1 else 0.08, "link_ac" if i == 1 else "link_bc"))
        tip = "tool" if i == 1 else "tip_2"
        el.append(Joint(f"joint_{tip}", "fixed", f"dist_{i}", tip, xyz=(fb.l2, 0, 0)))
        el.append(
            Link(
                tip,
                (Shape("cylinder", (0, 0, 0.02), (0, 0, 0), (0.015, 0.12), "tool"),),
                (0, 0, 0.02),
                0.1,
                (1e-4, 1e-4, 1e-5),
            )
        )
    return Description(FIVEBAR_NAME, None, tuple(el), ("tool", "tip_2"), "3d", ("q1", "q2"))


def fivebar_urdf_text(fb: FiveBar = FiveBar()) -> str:
    """URDF of the five-bar (closure in :func:`fivebar_sidecar_text`)."""
    from pkm.describe.urdf_gen import _urdf_lines, fmt_float

    head = [
        f"<!-- Generated by pkm-kinematics (pkm.describe.fivebar): planar 2-RRR five-bar, d = {fmt_float(fb.d)} m, "
        f"l1 = {fmt_float(fb.l1)} m, l2 = {fmt_float(fb.l2)} m.",
        "     Loop closure (tool = tip_2) is in the closure sidecar next to this file. -->",
    ]
    return "\n".join(_urdf_lines(describe_fivebar(fb), head)) + "\n"


def fivebar_sidecar_text(fb: FiveBar = FiveBar()) -> str:
    """Closure sidecar of the five-bar (community format)."""
    doc = {"closed_loop": [["tool", "tip_2"]], "type": ["3d"], "name_mot": ["q1", "q2"]}
    return (
        "# Loop closure of fivebar.urdf (Extended URDF community format), generated by pkm.describe.fivebar.\n"
        + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
    )
