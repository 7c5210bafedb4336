"""URDF and closure-sidecar generator for the paper's machine.

The committed assets in ``urdf/`` are this module's output for the paper's
designs; a test keeps them equal. The kinematic tree (all frames at z = 0):

    base_link --rho1 (prismatic, axis r1)--> slider1 --joint_A (revolute z)--> link_AC --fixed--> tool (C)
    base_link --rho2 (prismatic, axis r2)--> slider2 --joint_B (revolute z)--> link_BC --fixed--> C_BC (C)
    base_link --rho3 (prismatic, axis r3)--> table --fixed--> workpiece          (or a fixed table)

The revolute joint C is the point closure ``tool`` = ``C_BC`` of the sidecar.
At joint_A = 0 link AC points along -r1 (towards O), so the working mode of
PAPER.md section 2 is |joint_A| < 90 deg; likewise for joint_B. Geometry is
primitive boxes and cylinders; masses and inertias are those of solid
aluminium/steel blocks of the drawn sizes.
"""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from .design import Design
from .errors import DesignError
from .frames import slider_axes_world, table_angle

__all__ = ["ASSET_NAMES", "design_for_asset", "sidecar_text", "urdf_text", "write_assets"]

#: Bundled asset names and the design each is generated from.
ASSET_NAMES = ("assisted_pkm", "orthoglide_2dof")

_ALU, _STEEL = 2700.0, 7850.0  # kg/m^3

_MATERIALS = {
    "rail": (0.55, 0.57, 0.60, 1.0),
    "slider": (0.15, 0.35, 0.75, 1.0),
    "link_ac": (0.95, 0.55, 0.10, 1.0),
    "link_bc": (0.20, 0.70, 0.30, 1.0),
    "joint": (0.20, 0.20, 0.20, 1.0),
    "tool": (0.85, 0.10, 0.10, 1.0),
    "table": (0.30, 0.30, 0.35, 1.0),
    "workpiece": (0.80, 0.65, 0.40, 1.0),
}


def design_for_asset(name: str) -> Design:
    """The design a bundled asset is generated from (the paper's Orthoglide, theta1 = 45 deg)."""
    if name == "assisted_pkm":
        return Design.from_degrees(45.0, 45.0, table=True)
    if name == "orthoglide_2dof":
        return Design.from_degrees(45.0, 45.0, table=False)
    raise DesignError(f"unknown asset '{name}'; bundled assets: {', '.join(ASSET_NAMES)}")


def _f(v: float) -> str:
    """Shortest round-trip text of a float (full precision), tiny values as 0."""
    v = float(v)
    if abs(v) < 1e-15:
        return "0"
    return repr(int(v)) if v == int(v) and abs(v) < 1e15 else repr(v)


def _v(*vals: float) -> str:
    return " ".join(_f(v) for v in vals)


def _box_inertia(mass: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return (
        mass * (sy * sy + sz * sz) / 12.0,
        mass * (sx * sx + sz * sz) / 12.0,
        mass * (sx * sx + sy * sy) / 12.0,
    )


class _Writer:
    def __init__(self):
        self.lines: list[str] = []

    def link(self, name: str, shapes: list[tuple], density: float | None = None, mass_box=None):
        """A link with visual+collision shapes; inertia of box ``mass_box`` = (xyz, size)."""
        w = self.lines
        w.append(f'  <link name="{name}">')
        if mass_box is not None:
            (cx, cy, cz), (sx, sy, sz), rho = mass_box
            m = rho * sx * sy * sz
            ixx, iyy, izz = _box_inertia(m, sx, sy, sz)
            w.append("    <inertial>")
            w.append(f'      <origin xyz="{_v(cx, cy, cz)}" rpy="0 0 0"/>')
            w.append(f'      <mass value="{_f(m)}"/>')
            w.append(
                f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>'
            )
            w.append("    </inertial>")
        for tag in ("visual", "collision"):
            for shape in shapes:
                kind, xyz, rpy, dims, mat = shape
                w.append(f"    <{tag}>")
                w.append(f'      <origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>')
                if kind == "box":
                    geo = f'<box size="{_v(*dims)}"/>'
                else:
                    geo = f'<cylinder radius="{_f(dims[0])}" length="{_f(dims[1])}"/>'
                w.append(f"      <geometry>{geo}</geometry>")
                if tag == "visual":
                    w.append(f'      <material name="{mat}"/>')
                w.append(f"    </{tag}>")
        w.append("  </link>")

    def joint(self, name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=None, limits=None):
        w = self.lines
        w.append(f'  <joint name="{name}" type="{kind}">')
        w.append(f'    <parent link="{parent}"/>')
        w.append(f'    <child link="{child}"/>')
        w.append(f'    <origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>')
        if axis is not None:
            w.append(f'    <axis xyz="{_v(*axis)}"/>')
        if limits is not None:
            lo, hi, effort, vel = limits
            w.append(
                f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" velocity="{_f(vel)}"/>'
            )
        w.append("  </joint>")


def urdf_text(design: Design, name: str | None = None) -> str:
    """URDF (XML text) of a design: the open-chain tree, closures in the sidecar.

    Args:
        design: Design parameters (gamma1, theta1 in rad; L and limits in m).
        name: Robot name; defaults to ``assisted_pkm`` / ``orthoglide_2dof``.
    """
    name = name or ("assisted_pkm" if design.table else "orthoglide_2dof")
    L = design.length
    r1, r2, r3 = slider_axes_world(design)
    w = _Writer()
    w.lines += [
        '<?xml version="1.0"?>',
        "<!-- Generated by pkm-kinematics (pkm.urdf_gen) from design parameters:",
        f"     gamma1 = {_f(design.gamma1_deg)} deg, theta1 = {_f(design.theta1_deg)} deg, L = {_f(L)} m,",
        "     rho limits = "
        + ", ".join(f"[{_f(lo)}, {_f(hi)}]" for lo, hi in design.rho_limits)
        + " m.",
        "     Loop closure C (tool = C_BC) is in the closure sidecar next to this file. -->",
        f'<robot name="{name}">',
    ]
    for mat, rgba in _MATERIALS.items():
        w.lines.append(f'  <material name="{mat}"><color rgba="{_v(*rgba)}"/></material>')

    # base: one rail per slider (drawn along the slider's range) and the table guide
    shapes = []
    for i, r in enumerate((r1, r2)):
        lo, hi = design.rho_limits[i]
        mid, span = (lo + hi) / 2.0, (hi - lo) + 0.2 * L
        ang = math.atan2(r[1], r[0])
        shapes.append(("box", (mid * r[0], mid * r[1], -0.05 * L), (0, 0, ang), (span, 0.06 * L, 0.04 * L), "rail"))
    if design.table:
        lo, hi = design.rho_limits[2]
        mid, span = (lo + hi) / 2.0, (hi - lo) + 0.8 * L
        ang = math.atan2(r3[1], r3[0])
        for off in (-0.25 * L, 0.25 * L):
            # two guide rails, parallel to r3, offset sideways
            n = (-r3[1] * off, r3[0] * off)
            shapes.append(("box", (mid * r3[0] + n[0], mid * r3[1] + n[1], -0.3 * L), (0, 0, ang),
                           (span, 0.05 * L, 0.04 * L), "rail"))
    w.link("base_link", shapes, mass_box=((0, 0, -0.05 * L), (0.4 * L, 0.4 * L, 0.04 * L), _STEEL))

    slider_size = (0.16 * L, 0.10 * L, 0.06 * L)
    for i, r, side, leg in ((1, r1, "A", "AC"), (2, r2, "B", "BC")):
        lo, hi = design.rho_limits[i - 1]
        ang = math.atan2(r[1], r[0])
        w.joint(f"rho{i}", "prismatic", "base_link", f"slider{i}", rpy=(0, 0, ang), axis=(1, 0, 0),
                limits=(lo, hi, 2000.0, 2.0))
        w.link(f"slider{i}", [("box", (0, 0, -0.01 * L), (0, 0, 0), slider_size, "slider")],
               mass_box=((0, 0, -0.01 * L), slider_size, _ALU))
        # at joint angle 0 the link points along -r_i (rpy yaw = pi)
        w.joint(f"joint_{side}", "revolute", f"slider{i}", f"link_{leg}", rpy=(0, 0, math.pi),
                axis=(0, 0, 1), limits=(-math.pi, math.pi, 0.0, 10.0))
        z = (0.04 if leg == "AC" else 0.07) * L
        bar = (L, 0.04 * L, 0.02 * L)
        w.link(
            f"link_{leg}",
            [
                ("box", (L / 2.0, 0, z), (0, 0, 0), bar, f"link_{leg.lower()}"),
                ("cylinder", (0, 0, z / 2.0), (0, 0, 0), (0.03 * L, z + 0.03 * L), "joint"),
            ],
            mass_box=((L / 2.0, 0, z), bar, _ALU),
        )
    w.joint("joint_tool", "fixed", "link_AC", "tool", xyz=(L, 0, 0))
    tool_len = 0.25 * L
    w.link("tool", [("cylinder", (0, 0, 0.1 * L - tool_len / 2.0), (0, 0, 0), (0.015 * L, tool_len), "tool")],
           mass_box=((0, 0, 0.1 * L - tool_len / 2.0), (0.03 * L, 0.03 * L, tool_len), _STEEL))
    w.joint("joint_C_BC", "fixed", "link_BC", "C_BC", xyz=(L, 0, 0))
    w.link("C_BC", [("cylinder", (0, 0, 0.07 * L), (0, 0, 0), (0.025 * L, 0.05 * L), "joint")],
           mass_box=((0, 0, 0.07 * L), (0.05 * L, 0.05 * L, 0.05 * L), _STEEL))

    tab = (0.9 * L, 0.9 * L, 0.05 * L)
    work = (0.6 * L, 0.6 * L, 0.05 * L)
    if design.table:
        lo, hi = design.rho_limits[2]
        w.joint("rho3", "prismatic", "base_link", "table", rpy=(0, 0, table_angle(design)), axis=(0, 1, 0),
                limits=(lo, hi, 2000.0, 1.0))
    else:
        w.joint("table_mount", "fixed", "base_link", "table", rpy=(0, 0, table_angle(design)))
    w.link("table", [("box", (0, 0, -0.25 * L), (0, 0, 0), tab, "table")],
           mass_box=((0, 0, -0.25 * L), tab, _ALU))
    w.joint("joint_workpiece", "fixed", "table", "workpiece")
    w.link("workpiece", [("box", (0, 0, -0.2 * L), (0, 0, 0), work, "workpiece")],
           mass_box=((0, 0, -0.2 * L), work, _ALU))
    w.lines.append("</robot>")
    return "\n".join(w.lines) + "\n"


def sidecar_text(design: Design, name: str | None = None) -> str:
    """Closure sidecar (YAML) in the community format, plus a ``design`` extension key.

    Keys: ``closed_loop`` (frame pairs), ``type`` ('3d' per pair), ``name_mot``
    (actuated joints, in the paper's order rho1, rho2[, rho3]) and ``design``
    (this package's design parameters; other tools ignore it).
    """
    name = name or ("assisted_pkm" if design.table else "orthoglide_2dof")
    doc = {
        "closed_loop": [["tool", "C_BC"]],
        "type": ["3d"],
        "name_mot": ["rho1", "rho2", "rho3"] if design.table else ["rho1", "rho2"],
        "design": design.as_dict(),
    }
    head = (
        f"# Loop closures of {name}.urdf (Extended URDF community format).\n"
        "# Generated by pkm-kinematics (pkm.urdf_gen); 'design' is this package's extension.\n"
    )
    return head + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def write_assets(design: Design, out_dir, name: str | None = None) -> tuple[Path, Path]:
    """Write ``<name>.urdf`` and ``<name>.closures.yaml`` into ``out_dir``.

    Returns:
        The two paths written.
    """
    name = name or ("assisted_pkm" if design.table else "orthoglide_2dof")
    out = Path(out_dir)
    urdf_path, side_path = out / f"{name}.urdf", out / f"{name}.closures.yaml"
    urdf_path.write_text(urdf_text(design, name))
    side_path.write_text(sidecar_text(design, name))
    return urdf_path, side_path
