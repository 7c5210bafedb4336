"""MJCF writer of any description (MuJoCo, and Pinocchio's MJCF parser), and of the paper's machine.

Same kinematics, geometry and inertias as the URDF (:mod:`pkm.describe.description`).
Closures are ``<equality>`` constraints between sites at their frames (``<connect>``
for '3d', ``<weld>`` for '6d'); position actuators drive the actuated joints. Everything
sits in one root body (Pinocchio parses only the first top-level body). For the paper's
machine the loop closure is an ``<equality><connect site1 site2>`` named ``C`` between
sites at C on both links; position actuators drive rho1, rho2 (and rho3).
Contacts are disabled: the model is kinematic, its geoms overlap at the joints.
The design parameters travel in ``<custom><text name="pkm_design">`` (JSON).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from xml.sax.saxutils import escape as xml_escape

from pkm.describe.description import Description, default_name, describe
from pkm.describe.urdf_gen import design_comment, fmt_float
from pkm.errors import DesignError
from pkm.paper.design import Design

__all__ = ["ACTUATOR_GAINS", "description_mjcf_text", "mjcf_text", "rpy_to_quat", "write_mjcf"]

#: Stiff equality constraints (time constant 0.5 ms, impedance 0.99-0.9999).
_SOLVER = 'solref="0.0005 1" solimp="0.99 0.9999 0.001"'
#: Position-actuator stiffness (N/m) and damping (N s/m) of the generated MJCF.
ACTUATOR_GAINS = (2.0e5, 4.0e3)


def rpy_to_quat(r: float, p: float, y: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of the URDF rotation Rz(y) Ry(p) Rx(r)."""
    cr, sr = math.cos(r / 2), math.sin(r / 2)
    cp, sp = math.cos(p / 2), math.sin(p / 2)
    cy, sy = math.cos(y / 2), math.sin(y / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def _v(*vals) -> str:
    return " ".join(fmt_float(v) for v in vals)


def _geom(lk, k: int, s, ind: str, desc: Description, meshes: dict) -> str:
    """The ``<geom>`` of a shape (contacts off: the model is kinematic)."""
    if s.kind == "box":
        kind, size = "box", _v(*(d / 2 for d in s.dims))
    elif s.kind in ("cylinder", "capsule"):
        kind, size = s.kind, _v(s.dims[0], s.dims[1] / 2)
    elif s.kind == "sphere":
        kind, size = "sphere", _v(s.dims[0])
    else:
        kind, size = "mesh", ""
    head = f'{ind}  <geom name="{lk.name}_{k}" type="{kind}" '
    head += f'mesh="{meshes[(s.mesh, tuple(s.dims))]}" ' if kind == "mesh" else f'size="{size}" '
    colour = ""
    if s.rgba is not None:
        colour = f' rgba="{_v(*s.rgba)}"'
    elif s.material is not None and s.material in desc.material_colours:
        colour = f' material="{s.material}"'
    return head + f'pos="{_v(*s.xyz)}" quat="{_v(*rpy_to_quat(*s.rpy))}"{colour} contype="0" conaffinity="0"/>'


def _joint(joint, ind: str) -> list[str]:
    if joint is None or joint.kind == "fixed":
        return []
    if joint.kind == "floating":
        return [f'{ind}  <freejoint name="{joint.name}"/>']
    if joint.kind == "spherical":
        return [f'{ind}  <joint name="{joint.name}" type="ball" damping="1"/>']
    kind = "slide" if joint.kind == "prismatic" else "hinge"
    rng = ""
    if joint.limits is not None and joint.kind != "continuous":
        lo, hi = joint.limits[:2]
        if math.isfinite(lo) and math.isfinite(hi):
            rng = f' range="{fmt_float(lo)} {fmt_float(hi)}"'
    return [f'{ind}  <joint name="{joint.name}" type="{kind}" axis="{_v(*joint.axis)}"{rng} damping="1"/>']


def _body(desc: Description, link_name: str, depth: int, joint=None, site_size: float = 0.01, meshes=None) -> list[str]:
    ind = "  " * depth
    links = {lk.name: lk for lk in desc.links}
    lk = links[link_name]
    head = f'{ind}<body name="{lk.name}"'
    if joint is not None:
        head += f' pos="{_v(*joint.xyz)}" quat="{_v(*rpy_to_quat(*joint.rpy))}"'
    out = [head + ">"]
    out += _joint(joint, ind)
    if lk.mass > 0 or any(lk.inertia):
        if any(lk.products):
            ixy, ixz, iyz = lk.products
            inertia = f'fullinertia="{_v(*lk.inertia, ixy, ixz, iyz)}"'
        else:
            inertia = f'diaginertia="{_v(*lk.inertia)}"'
        out.append(f'{ind}  <inertial pos="{_v(*lk.com)}" mass="{fmt_float(lk.mass)}" {inertia}/>')
    for k, s in enumerate(lk.shapes):
        out.append(_geom(lk, k, s, ind, desc, meshes or {}))
    if any(lk.name in c[:2] for c in desc.closure_list):
        out.append(f'{ind}  <site name="{lk.name}_site" pos="0 0 0" size="{fmt_float(site_size)}"/>')
    for j in desc.joints:
        if j.parent == lk.name:
            out += _body(desc, j.child, depth + 1, j, site_size, meshes)
    out.append(f"{ind}</body>")
    return out


def _meshes(desc: Description) -> dict:
    """(file, scale) -> asset name of every mesh of the description."""
    out: dict = {}
    for lk in desc.links:
        for s in lk.shapes:
            if s.kind == "mesh" and (s.mesh, tuple(s.dims)) not in out:
                out[(s.mesh, tuple(s.dims))] = f"mesh{len(out)}_{Path(str(s.mesh)).stem}"
    return out


def description_mjcf_text(
    desc: Description,
    header: list[str] | None = None,
    custom: dict | None = None,
    site_size: float = 0.005,
    closure_names: tuple | None = None,
) -> str:
    """MJCF (XML text) of any :class:`~pkm.describe.description.Description`, closures included.

    The tree is nested bodies under one root body (Pinocchio parses only the first
    top-level body; a floating root is that body with a ``<freejoint>``); each closure is an
    ``<equality>`` between sites at its two frames: ``<connect>`` for '3d', ``<weld>`` for
    '6d'; every actuated joint gets a position actuator (gains :data:`ACTUATOR_GAINS`,
    ``ctrlrange`` its limits when finite). Contacts are off (a kinematic model whose geoms
    overlap at the joints); bodies without an inertia get MuJoCo's lower bounds
    (``boundmass``, ``boundinertia``). A description with ``home_joints`` (one read from a
    loaded robot) gets a keyframe ``home`` (its closed home configuration), which
    :func:`pkm.load` reads back as the robot's home.

    Args:
        desc: The description.
        header: XML comment lines after the declaration.
        custom: ``<custom><text name data>`` entries (name -> text).
        site_size: Radius of the closure sites, m.
        closure_names: Names of the equality constraints (default ``closure1``, ...).
    """
    kp, kv = ACTUATOR_GAINS
    closures = desc.closure_list
    names = closure_names or tuple(f"closure{k + 1}" for k in range(len(closures)))
    w = [
        '<?xml version="1.0"?>',
        *(header or []),
        f'<mujoco model="{desc.name}">',
        '  <compiler angle="radian" autolimits="true" boundmass="1e-06" boundinertia="1e-12"/>',
        '  <option timestep="0.0005" integrator="implicitfast"><flag contact="disable"/></option>',
    ]
    if custom:
        w.append("  <custom>")
        w += [f"    <text name=\"{k}\" data='{v}'/>" for k, v in custom.items()]
        w.append("  </custom>")
    meshes = _meshes(desc)
    w.append("  <asset>")
    for mat, rgba in desc.material_colours.items():
        w.append(f'    <material name="{mat}" rgba="{_v(*rgba)}"/>')
    for (f, scale), mname in meshes.items():
        w.append(f'    <mesh name="{mname}" file="{xml_escape(str(f), {chr(34): "&quot;"})}" scale="{_v(*scale)}"/>')
    w += ["  </asset>", "  <worldbody>"]
    root = desc.links[0].name
    roots = [j for j in desc.joints if j.parent == root]
    if any(j.kind == "floating" for j in roots):
        if len(roots) != 1:
            raise DesignError("a floating robot must have one free joint and nothing else on its root")
        w += _body(desc, roots[0].child, 2, roots[0], site_size, meshes)
    else:
        w += _body(desc, root, 2, None, site_size, meshes)
    w.append("  </worldbody>")
    if closures:
        w.append("  <equality>")
        for name, (a, b, t) in zip(names, closures, strict=True):
            tag = "connect" if t == "3d" else "weld"
            w.append(f'    <{tag} name="{name}" site1="{a}_site" site2="{b}_site" {_SOLVER}/>')
        w.append("  </equality>")
    w.append("  <actuator>")
    for j in desc.joints:
        if j.name in desc.actuated:
            rng = ""
            if j.limits is not None and all(math.isfinite(x) for x in j.limits[:2]):
                rng = f' ctrlrange="{fmt_float(j.limits[0])} {fmt_float(j.limits[1])}"'
            w.append(
                f'    <position name="act_{j.name}" joint="{j.name}" kp="{fmt_float(kp)}" kv="{fmt_float(kv)}"{rng}/>'
            )
    w.append("  </actuator>")
    if desc.home_joints is not None:
        w += ["  <keyframe>", f'    <key name="home" qpos="{_v(*_home_qpos(desc))}"/>', "  </keyframe>"]
    w.append("</mujoco>")
    return "\n".join(w) + "\n"


def _home_qpos(desc: Description) -> list[float]:
    """The ``qpos`` of the keyframe ``home``: ``desc.home_joints`` in MuJoCo's joint order (the
    bodies depth first, as :func:`_body` writes them), a joint it leaves out at its ``qpos0``
    (0, the unit quaternion; a free joint at its body's pose)."""
    home = desc.home_joints or {}
    children: dict = {}
    for j in desc.joints:
        children.setdefault(j.parent, []).append(j)
    out: list[float] = []
    stack = list(reversed(children.get(desc.links[0].name, [])))
    while stack:
        j = stack.pop()
        if j.kind == "floating":
            out += [*j.xyz, *rpy_to_quat(*j.rpy)]
        elif j.kind == "spherical":
            out += list(home.get(j.name, (1.0, 0.0, 0.0, 0.0)))
        elif j.kind != "fixed":
            out += list(home.get(j.name, (0.0,)))
        stack += reversed(children.get(j.child, []))
    return out


def mjcf_text(design: Design, name: str | None = None) -> str:
    """MJCF (XML text) of a design, closure included."""
    desc = describe(design, name, "3d")
    return description_mjcf_text(
        desc,
        header=[
            *design_comment(design, "pkm.describe.mjcf_gen"),
            "     Loop closure C: equality/connect between the sites at C of links AC and BC. -->",
        ],
        custom={"pkm_design": json.dumps(design.as_dict())},
        site_size=0.01 * design.length,
        closure_names=("C",),
    )


def write_mjcf(design: Design, out_dir, name: str | None = None) -> Path:
    """Write ``<name>.xml`` (MJCF) into ``out_dir`` (must exist); returns its path."""
    name = name or default_name(design)
    p = Path(out_dir) / f"{name}.xml"
    p.write_text(mjcf_text(design, name))
    return p
