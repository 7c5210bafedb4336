"""A tool-neutral description of a machine (links, joints, shapes, inertias, closures).

Producers: :func:`describe` (the paper's machine, from design parameters),
:func:`pkm.describe.fivebar.describe_fivebar`, and :func:`pkm.describe.from_robot.describe_robot`
(any loaded robot). Serialised to URDF by
:mod:`pkm.describe.urdf_gen` and to MJCF by :mod:`pkm.describe.mjcf_gen`, so both formats carry
the same kinematics, geometry and inertias. All frames lie in the plane z = 0;
lengths in m, angles in rad, masses in kg, inertias in kg m^2.

The tree (closure C in the sidecar):

    base_link --rho1 (prismatic, axis r1)--> slider1 --joint_A (revolute z)--> link_AC --fixed--> tool (C)
    base_link --rho2 (prismatic, axis r2)--> slider2 --joint_B (revolute z)--> link_BC --fixed--> C_BC (C)
    base_link --rho3 (prismatic, axis r3)--> table --fixed--> workpiece          (or a fixed table)

At joint_A = 0 link AC points along -r1 (towards O), so the working mode of
docs/model.md section 2 is |joint_A| < 90 deg; likewise for joint_B. With
``closure="6d"`` the revolute C is an explicit joint ``joint_C`` on link AC
(child ``C_link``) and the closure welds ``C_link`` to ``C_BC``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pkm.errors import DesignError
from pkm.paper.design import Design
from pkm.paper.frames import slider_axes_world, table_angle

__all__ = [
    "JOINT_KINDS",
    "MATERIALS",
    "SHAPE_KINDS",
    "Description",
    "Joint",
    "Link",
    "Shape",
    "default_name",
    "describe",
]

_ALU, _STEEL = 2700.0, 7850.0  # kg/m^3

#: Material colours (RGBA) used by both formats and the viewer.
MATERIALS = {
    "rail": (0.55, 0.57, 0.60, 1.0),
    "slider": (0.15, 0.35, 0.75, 1.0),
    "link_ac": (0.95, 0.55, 0.10, 1.0),
    "link_bc": (0.20, 0.70, 0.30, 1.0),
    "joint": (0.20, 0.20, 0.20, 1.0),
    "tool": (0.85, 0.10, 0.10, 1.0),
    "table": (0.30, 0.30, 0.35, 1.0),
    "workpiece": (0.80, 0.65, 0.40, 1.0),
}


#: Shape kinds and what their ``dims`` hold (m; a mesh's dims are its scale factors).
SHAPE_KINDS = {
    "box": "full sizes x, y, z",
    "cylinder": "radius, length (along z)",
    "sphere": "radius",
    "capsule": "radius, length of the cylinder part (along z)",
    "mesh": "scale x, y, z of the file's vertices",
}
#: Joint kinds of a description (URDF's names; ``spherical`` is a ball joint, nq 4).
JOINT_KINDS = ("prismatic", "revolute", "continuous", "fixed", "spherical", "floating")


@dataclass(frozen=True)
class Shape:
    """A visual (and collision) shape in its link's frame.

    Attributes:
        kind: One of :data:`SHAPE_KINDS`: "box" (dims = full sizes x, y, z), "cylinder"
            (radius, length, along z), "sphere" (radius), "capsule" (radius, length) or
            "mesh" (dims = scale; the file in ``mesh``).
        xyz, rpy: Placement in the link frame (m, rad; URDF's roll-pitch-yaw).
        dims: Sizes (m), see ``kind``.
        material: Name of a material of the description (``Description.materials``, default
            :data:`MATERIALS`), or None.
        rgba: Colour (0-1) of this shape, or None (the material's, else the viewer's default).
        mesh: Mesh file (absolute path or URI) for kind "mesh".
    """

    kind: str
    xyz: tuple
    rpy: tuple
    dims: tuple
    material: str | None = None
    rgba: tuple | None = None
    mesh: str | None = None


@dataclass(frozen=True)
class Link:
    """A rigid body: shapes (visual = collision), centre of mass (m), mass (kg), inertia
    at the centre of mass in the link's axes (kg m^2): diagonal ``inertia`` (ixx, iyy, izz)
    and ``products`` (ixy, ixz, iyz)."""

    name: str
    shapes: tuple = ()
    com: tuple = (0.0, 0.0, 0.0)
    mass: float = 0.0
    inertia: tuple = (0.0, 0.0, 0.0)
    products: tuple = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Joint:
    """A joint: ``kind`` one of :data:`JOINT_KINDS`; placement (xyz m, rpy rad) in the parent
    link's frame, ``axis`` (unit, in the joint frame) for 1-dof joints.

    Limits are (lo, hi, effort, velocity) in m or rad, N or N m, m/s or rad/s; lo and hi
    may be infinite (no position limit).
    """

    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple = (0.0, 0.0, 0.0)
    rpy: tuple = (0.0, 0.0, 0.0)
    axis: tuple | None = None
    limits: tuple | None = None


@dataclass(frozen=True)
class Description:
    """Links and joints in writing order (the first link is the root), the closures and
    the actuated joints.

    Attributes:
        design: The paper's :class:`Design` the description was made from, None for any other machine.
        closure, closure_type: The one closure of a single-loop machine (frame pair, '3d'/'6d');
            ``()`` for a serial robot.
        closures: Every closure as (frame_a, frame_b, type) triples; when given it replaces
            ``closure``/``closure_type`` (see :attr:`closure_list`).
        materials: Material name -> RGBA of the shapes' ``material`` names (None: :data:`MATERIALS`).
        effector: The task frame (the robot's effector), or None.
        reference: The frame that task is measured in (``"world"`` for the world), or None.
        rows: The task's rows (:func:`pkm.core.task.parse_axes` spelling), or None.
        home: The actuator values of the home configuration (m or rad, in ``actuated``
            order), or None.
        home_joints: Joint name -> coordinates of the home configuration as an MJCF keyframe
            holds them (hinge rad, slide m, ball quaternion w, x, y, z; joints left out at
            their zero), or None.
    """

    name: str
    design: Design | None
    elements: tuple = field(default_factory=tuple)
    closure: tuple = ("tool", "C_BC")
    closure_type: str = "3d"
    actuated: tuple = ("rho1", "rho2", "rho3")
    closures: tuple = ()
    materials: dict | None = None
    effector: str | None = None
    reference: str | None = None
    rows: tuple[str, ...] | None = None
    home: tuple[float, ...] | None = None
    home_joints: dict | None = None

    @property
    def closure_list(self) -> tuple:
        """Every closure as (frame_a, frame_b, type) triples."""
        if self.closures or not self.closure:
            return tuple(self.closures)
        return ((self.closure[0], self.closure[1], self.closure_type),)

    @property
    def material_colours(self) -> dict:
        """Material name -> RGBA (:attr:`materials`, else :data:`MATERIALS`)."""
        return dict(MATERIALS if self.materials is None else self.materials)

    @property
    def links(self) -> list[Link]:
        return [e for e in self.elements if isinstance(e, Link)]

    @property
    def joints(self) -> list[Joint]:
        return [e for e in self.elements if isinstance(e, Joint)]


def default_name(design: Design) -> str:
    """``assisted_pkm`` with the table, ``orthoglide_2dof`` without."""
    return "assisted_pkm" if design.table else "orthoglide_2dof"


def _solid(name, shapes, box, density) -> Link:
    (cx, cy, cz), (sx, sy, sz) = box
    m = density * sx * sy * sz
    inertia = (m * (sy * sy + sz * sz) / 12.0, m * (sx * sx + sz * sz) / 12.0, m * (sx * sx + sy * sy) / 12.0)
    return Link(name, tuple(shapes), (cx, cy, cz), m, inertia)


def describe(design: Design, name: str | None = None, closure: str = "3d") -> Description:
    """The machine of a design.

    Args:
        design: Design parameters.
        name: Robot name (default :func:`default_name`).
        closure: ``"3d"`` (point closure, revolute C implicit) or ``"6d"``
            (explicit ``joint_C``, rigid closure).
    """
    if closure not in ("3d", "6d"):
        raise DesignError(f"closure must be '3d' or '6d', got {closure!r}")
    name = name or default_name(design)
    L = design.length
    r1, r2, r3 = slider_axes_world(design)
    el: list = []

    shapes = []
    for i, r in enumerate((r1, r2)):
        lo, hi = design.rho_limits[i]
        mid, span = (lo + hi) / 2.0, (hi - lo) + 0.2 * L
        ang = math.atan2(r[1], r[0])
        shapes.append(
            Shape("box", (mid * r[0], mid * r[1], -0.05 * L), (0, 0, ang), (span, 0.06 * L, 0.04 * L), "rail")
        )
    if design.table:
        lo, hi = design.rho_limits[2]
        mid, span = (lo + hi) / 2.0, (hi - lo) + 0.8 * L
        ang = math.atan2(r3[1], r3[0])
        for off in (-0.25 * L, 0.25 * L):  # two guide rails parallel to r3
            n = (-r3[1] * off, r3[0] * off)
            shapes.append(
                Shape(
                    "box",
                    (mid * r3[0] + n[0], mid * r3[1] + n[1], -0.3 * L),
                    (0, 0, ang),
                    (span, 0.05 * L, 0.04 * L),
                    "rail",
                )
            )
    el.append(_solid("base_link", shapes, ((0, 0, -0.05 * L), (0.4 * L, 0.4 * L, 0.04 * L)), _STEEL))

    slider = (0.16 * L, 0.10 * L, 0.06 * L)
    for i, r, side, leg in ((1, r1, "A", "AC"), (2, r2, "B", "BC")):
        lo, hi = design.rho_limits[i - 1]
        ang = math.atan2(r[1], r[0])
        el.append(
            Joint(
                f"rho{i}",
                "prismatic",
                "base_link",
                f"slider{i}",
                rpy=(0, 0, ang),
                axis=(1, 0, 0),
                limits=(lo, hi, 2000.0, 2.0),
            )
        )
        el.append(
            _solid(
                f"slider{i}",
                [Shape("box", (0, 0, -0.01 * L), (0, 0, 0), slider, "slider")],
                ((0, 0, -0.01 * L), slider),
                _ALU,
            )
        )
        el.append(
            Joint(
                f"joint_{side}",
                "revolute",
                f"slider{i}",
                f"link_{leg}",
                rpy=(0, 0, math.pi),
                axis=(0, 0, 1),
                limits=(-math.pi, math.pi, 0.0, 10.0),
            )
        )
        z = (0.04 if leg == "AC" else 0.07) * L
        bar = (L, 0.04 * L, 0.02 * L)
        el.append(
            _solid(
                f"link_{leg}",
                [
                    Shape("box", (L / 2.0, 0, z), (0, 0, 0), bar, f"link_{leg.lower()}"),
                    Shape("cylinder", (0, 0, z / 2.0), (0, 0, 0), (0.03 * L, z + 0.03 * L), "joint"),
                ],
                ((L / 2.0, 0, z), bar),
                _ALU,
            )
        )
    el.append(Joint("joint_tool", "fixed", "link_AC", "tool", xyz=(L, 0, 0)))
    tool_len = 0.25 * L
    el.append(
        _solid(
            "tool",
            [Shape("cylinder", (0, 0, 0.1 * L - tool_len / 2.0), (0, 0, 0), (0.015 * L, tool_len), "tool")],
            ((0, 0, 0.1 * L - tool_len / 2.0), (0.03 * L, 0.03 * L, tool_len)),
            _STEEL,
        )
    )
    if closure == "6d":
        el.append(
            Joint(
                "joint_C",
                "revolute",
                "link_AC",
                "C_link",
                xyz=(L, 0, 0),
                axis=(0, 0, 1),
                limits=(-math.pi, math.pi, 0.0, 10.0),
            )
        )
        el.append(
            _solid(
                "C_link",
                [Shape("cylinder", (0, 0, 0.03 * L), (0, 0, 0), (0.02 * L, 0.03 * L), "joint")],
                ((0, 0, 0.03 * L), (0.04 * L, 0.04 * L, 0.03 * L)),
                _STEEL,
            )
        )
    el.append(Joint("joint_C_BC", "fixed", "link_BC", "C_BC", xyz=(L, 0, 0)))
    el.append(
        _solid(
            "C_BC",
            [Shape("cylinder", (0, 0, 0.07 * L), (0, 0, 0), (0.025 * L, 0.05 * L), "joint")],
            ((0, 0, 0.07 * L), (0.05 * L, 0.05 * L, 0.05 * L)),
            _STEEL,
        )
    )

    tab, work = (0.9 * L, 0.9 * L, 0.05 * L), (0.6 * L, 0.6 * L, 0.05 * L)
    if design.table:
        lo, hi = design.rho_limits[2]
        el.append(
            Joint(
                "rho3",
                "prismatic",
                "base_link",
                "table",
                rpy=(0, 0, table_angle(design)),
                axis=(0, 1, 0),
                limits=(lo, hi, 2000.0, 1.0),
            )
        )
    else:
        el.append(Joint("table_mount", "fixed", "base_link", "table", rpy=(0, 0, table_angle(design))))
    el.append(
        _solid("table", [Shape("box", (0, 0, -0.25 * L), (0, 0, 0), tab, "table")], ((0, 0, -0.25 * L), tab), _ALU)
    )
    el.append(Joint("joint_workpiece", "fixed", "table", "workpiece"))
    el.append(
        _solid(
            "workpiece", [Shape("box", (0, 0, -0.2 * L), (0, 0, 0), work, "workpiece")], ((0, 0, -0.2 * L), work), _ALU
        )
    )
    act = ("rho1", "rho2", "rho3") if design.table else ("rho1", "rho2")
    pair = ("tool", "C_BC") if closure == "3d" else ("C_link", "C_BC")
    return Description(name, design, tuple(el), pair, closure, act)
