"""URDF and closure-sidecar writer for the paper's machine (see :mod:`pkm.describe.description`).

The committed assets in ``urdf/`` are this module's output for the paper's
designs; a test keeps them equal.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import escape as xml_escape

import yaml

from pkm.core.task import axes_name, parse_axes
from pkm.describe.description import Description, Link, default_name, describe
from pkm.errors import DesignError
from pkm.paper.design import Design

__all__ = [
    "ASSET_NAMES",
    "description_sidecar_text",
    "description_urdf_text",
    "design_for_asset",
    "fmt_float",
    "sidecar_text",
    "urdf_text",
    "write_assets",
]

#: Bundled asset names (the paper's machine; the five-bar is written by :mod:`pkm.describe.fivebar`).
ASSET_NAMES = ("assisted_pkm", "orthoglide_2dof")


def design_for_asset(name: str) -> Design:
    """The design a bundled asset is generated from (the paper's Orthoglide, theta1 = 45 deg)."""
    if name == "assisted_pkm":
        return Design.from_degrees(45.0, 45.0, table=True)
    if name == "orthoglide_2dof":
        return Design.from_degrees(45.0, 45.0, table=False)
    raise DesignError(f"unknown asset '{name}'; bundled assets: {', '.join(ASSET_NAMES)}")


def fmt_float(v: float) -> str:
    """Shortest round-trip text of a float (full precision), tiny values as 0."""
    v = float(v)
    if abs(v) < 1e-15:
        return "0"
    return repr(int(v)) if v == int(v) and abs(v) < 1e15 else repr(v)


def _v(*vals: float) -> str:
    return " ".join(fmt_float(v) for v in vals)


def _geometry(s) -> str:
    """The URDF ``<geometry>`` child of a shape (a capsule is written as its cylinder)."""
    if s.kind == "box":
        return f'<box size="{_v(*s.dims)}"/>'
    if s.kind in ("cylinder", "capsule"):
        return f'<cylinder radius="{fmt_float(s.dims[0])}" length="{fmt_float(s.dims[1])}"/>'
    if s.kind == "sphere":
        return f'<sphere radius="{fmt_float(s.dims[0])}"/>'
    if s.kind == "mesh":
        return f'<mesh filename="{xml_escape(str(s.mesh), {chr(34): "&quot;"})}" scale="{_v(*s.dims)}"/>'
    raise DesignError(f"shape kind {s.kind!r} cannot be written to URDF")


def _link_lines(e) -> list[str]:
    w = [f'  <link name="{e.name}">']
    if e.mass or any(e.inertia):
        ixy, ixz, iyz = e.products
        w += [
            "    <inertial>",
            f'      <origin xyz="{_v(*e.com)}" rpy="0 0 0"/>',
            f'      <mass value="{fmt_float(e.mass)}"/>',
            f'      <inertia ixx="{fmt_float(e.inertia[0])}" ixy="{fmt_float(ixy)}" ixz="{fmt_float(ixz)}" '
            f'iyy="{fmt_float(e.inertia[1])}" iyz="{fmt_float(iyz)}" izz="{fmt_float(e.inertia[2])}"/>',
            "    </inertial>",
        ]
    for tag in ("visual", "collision"):
        for k, s in enumerate(e.shapes):
            w += [
                f"    <{tag}>",
                f'      <origin xyz="{_v(*s.xyz)}" rpy="{_v(*s.rpy)}"/>',
                f"      <geometry>{_geometry(s)}</geometry>",
            ]
            if tag == "visual" and s.rgba is not None:
                w.append(f'      <material name="{e.name}_{k}"><color rgba="{_v(*s.rgba)}"/></material>')
            elif tag == "visual" and s.material is not None:
                w.append(f'      <material name="{s.material}"/>')
            w.append(f"    </{tag}>")
    w.append("  </link>")
    return w


def _joint_lines(e) -> list[str]:
    kind = "revolute" if e.kind == "spherical" else e.kind  # a ball joint: converted by the sidecar
    w = [
        f'  <joint name="{e.name}" type="{kind}">',
        f'    <parent link="{e.parent}"/>',
        f'    <child link="{e.child}"/>',
        f'    <origin xyz="{_v(*e.xyz)}" rpy="{_v(*e.rpy)}"/>',
    ]
    if e.axis is not None:
        w.append(f'    <axis xyz="{_v(*e.axis)}"/>')
    elif e.kind == "spherical":
        w.append('    <axis xyz="0 0 1"/>')
    if e.limits is not None:
        lo, hi, eff, vel = e.limits
        pos = (
            f'lower="{fmt_float(lo)}" upper="{fmt_float(hi)}" '
            if e.kind in ("revolute", "prismatic") and math.isfinite(lo) and math.isfinite(hi)
            else ""
        )
        w.append(f'    <limit {pos}effort="{fmt_float(eff)}" velocity="{fmt_float(vel)}"/>')
    elif e.kind == "spherical":
        w.append('    <limit effort="0" velocity="0"/>')
    w.append("  </joint>")
    return w


def _urdf_lines(desc: Description, header: list[str]) -> list[str]:
    w = ['<?xml version="1.0"?>', *header, f'<robot name="{desc.name}">']
    for mat, rgba in desc.material_colours.items():
        w.append(f'  <material name="{mat}"><color rgba="{_v(*rgba)}"/></material>')
    for e in desc.elements:
        w += _link_lines(e) if isinstance(e, Link) else _joint_lines(e)
    w.append("</robot>")
    return w


def design_comment(design: Design, generator: str) -> list[str]:
    """Header comment lines naming the generator and the design parameters."""
    return [
        f"<!-- Generated by pkm-kinematics ({generator}) from design parameters:",
        f"     gamma1 = {fmt_float(design.gamma1_deg)} deg, theta1 = {fmt_float(design.theta1_deg)} deg, "
        f"L = {fmt_float(design.length)} m,",
        "     rho limits = " + ", ".join(f"[{fmt_float(lo)}, {fmt_float(hi)}]" for lo, hi in design.rho_limits) + " m.",
    ]


def urdf_text(design: Design, name: str | None = None, closure: str = "3d") -> str:
    """URDF (XML text) of a design: the open-chain tree; the closure goes in the sidecar.

    Args:
        design: Design parameters (gamma1, theta1 in rad; L and limits in m).
        name: Robot name; defaults to ``assisted_pkm`` / ``orthoglide_2dof``.
        closure: ``"3d"`` or ``"6d"`` (see :func:`pkm.describe.description.describe`).
    """
    desc = describe(design, name, closure)
    head = design_comment(design, "pkm.describe.urdf_gen")
    head.append(
        f"     Loop closure C ({desc.closure[0]} = {desc.closure[1]}) is in the closure sidecar next to this file. -->"
    )
    return "\n".join(_urdf_lines(desc, head)) + "\n"


def sidecar_text(design: Design, name: str | None = None, closure: str = "3d") -> str:
    """Closure sidecar (YAML) in the community format, plus a ``design`` extension key.

    Keys: ``closed_loop`` (frame pairs), ``type`` ('3d' or '6d' per pair),
    ``name_mot`` (actuated joints, in the paper's order rho1, rho2[, rho3]),
    ``effector: tool`` and ``reference: table`` (the default task: point C in the
    table frame T) and ``design`` (this package's design parameters; other tools
    ignore it).
    """
    desc = describe(design, name, closure)
    doc = {
        "closed_loop": [list(desc.closure)],
        "type": [desc.closure_type],
        "name_mot": list(desc.actuated),
        "effector": "tool",
        "reference": "table",
        "design": design.as_dict(),
    }
    head = (
        f"# Loop closures of {desc.name}.urdf (Extended URDF community format).\n"
        "# Generated by pkm-kinematics (pkm.describe.urdf_gen); 'design' is this package's extension.\n"
    )
    return head + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def description_urdf_text(desc: Description) -> str:
    """URDF (XML text) of any :class:`~pkm.describe.description.Description`: its open-chain tree.

    For robots of your own built from ``Link``/``Joint``/``Shape`` (as
    :mod:`pkm.describe.fivebar` does) or read from a loaded robot
    (:func:`pkm.describe.from_robot.describe_robot`); materials are ``desc.materials``
    (default :data:`~pkm.describe.description.MATERIALS`). The closures and the ball
    joints' conversions go in the sidecar (:func:`description_sidecar_text`).
    """
    return "\n".join(_urdf_lines(desc, [])) + "\n"


def description_sidecar_text(desc: Description) -> str:
    """Closure sidecar (YAML, community format) of any :class:`~pkm.describe.description.Description`.

    Keys ``closed_loop`` and ``type`` (``desc.closure_list``), ``name_mot``
    (``desc.actuated``), ``joint_name``/``joint_type`` (``SPHERICAL`` for the ball joints,
    written as revolute joints in the URDF), and the default task and home when the
    description has them: ``effector`` (``desc.effector``), ``reference``
    (``desc.reference``), ``rows`` (``desc.rows``, :func:`pkm.core.task.axes_name`
    spelling) and ``home`` (``desc.home``, m or rad). A description read from a loaded robot
    (:func:`pkm.describe.from_robot.describe_robot`) has all four, also where they are the
    ones the loader would derive (``reference: world``, the rows of the motion at home, the
    midpoint of the limits): loading the file gives the same ``robot.task`` and home
    without depending on how a version of the loader derives them.
    """
    closures = desc.closure_list
    doc: dict = {
        "closed_loop": [[a, b] for a, b, _ in closures],
        "type": [t for _, _, t in closures],
        "name_mot": list(desc.actuated),
    }
    balls = [j.name for j in desc.joints if j.kind == "spherical"]
    if balls:
        doc["joint_name"], doc["joint_type"] = balls, ["SPHERICAL"] * len(balls)
    if desc.effector is not None:
        doc["effector"] = desc.effector
    if desc.reference is not None:
        doc["reference"] = desc.reference
    if desc.rows is not None:
        doc["rows"] = axes_name(parse_axes(desc.rows))
    if desc.home is not None:
        doc["home"] = [float(v) for v in desc.home]
    what = "Loop closure" if len(closures) == 1 else "Loop closures"
    return f"# {what} of {desc.name}.urdf (Extended URDF community format).\n" + yaml.safe_dump(
        doc, sort_keys=False, default_flow_style=None
    )


def write_assets(design: Design, out_dir, name: str | None = None, closure: str = "3d") -> tuple[Path, Path]:
    """Write ``<name>.urdf`` and ``<name>.closures.yaml`` into ``out_dir`` (must exist).

    Returns:
        The two paths written.
    """
    name = name or default_name(design)
    out = Path(out_dir)
    urdf_path, side_path = out / f"{name}.urdf", out / f"{name}.closures.yaml"
    urdf_path.write_text(urdf_text(design, name, closure))
    side_path.write_text(sidecar_text(design, name, closure))
    return urdf_path, side_path
