"""MJCF writer for the paper's machine (MuJoCo, and Pinocchio's MJCF parser).

Same kinematics, geometry and inertias as the URDF (:mod:`pkm.describe.description`).
The loop closure is an ``<equality><connect site1 site2>`` between sites at C
on both links; position actuators drive rho1, rho2 (and rho3). Everything sits
in one root body ``base_link`` (Pinocchio parses only the first top-level body).
Contacts are disabled: the model is kinematic, its geoms overlap at the joints.
The design parameters travel in ``<custom><text name="pkm_design">`` (JSON).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import cast

from pkm.describe.description import MATERIALS, Description, default_name, describe
from pkm.describe.urdf_gen import design_comment, fmt_float
from pkm.paper.design import Design

__all__ = ["ACTUATOR_GAINS", "mjcf_text", "rpy_to_quat", "write_mjcf"]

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


def _body(desc: Description, link_name: str, depth: int, joint=None) -> list[str]:
    ind = "  " * depth
    links = {lk.name: lk for lk in desc.links}
    lk = links[link_name]
    head = f'{ind}<body name="{lk.name}"'
    if joint is not None:
        head += f' pos="{_v(*joint.xyz)}" quat="{_v(*rpy_to_quat(*joint.rpy))}"'
    out = [head + ">"]
    if joint is not None and joint.kind != "fixed":
        lo, hi = joint.limits[:2]
        kind = "slide" if joint.kind == "prismatic" else "hinge"
        out.append(
            f'{ind}  <joint name="{joint.name}" type="{kind}" axis="{_v(*joint.axis)}" '
            f'range="{fmt_float(lo)} {fmt_float(hi)}" damping="1"/>'
        )
    out.append(f'{ind}  <inertial pos="{_v(*lk.com)}" mass="{fmt_float(lk.mass)}" diaginertia="{_v(*lk.inertia)}"/>')
    for k, s in enumerate(lk.shapes):
        size = _v(*(d / 2 for d in s.dims)) if s.kind == "box" else _v(s.dims[0], s.dims[1] / 2)
        out.append(
            f'{ind}  <geom name="{lk.name}_{k}" type="{s.kind}" size="{size}" pos="{_v(*s.xyz)}" '
            f'quat="{_v(*rpy_to_quat(*s.rpy))}" material="{s.material}" contype="0" conaffinity="0"/>'
        )
    if lk.name in desc.closure:
        r_site = 0.01 * cast(Design, desc.design).length  # mjcf_text describes a design
        out.append(f'{ind}  <site name="{lk.name}_site" pos="0 0 0" size="{fmt_float(r_site)}"/>')
    for j in desc.joints:
        if j.parent == lk.name:
            out += _body(desc, j.child, depth + 1, j)
    out.append(f"{ind}</body>")
    return out


def mjcf_text(design: Design, name: str | None = None) -> str:
    """MJCF (XML text) of a design, closure included."""
    desc = describe(design, name, "3d")
    kp, kv = ACTUATOR_GAINS
    w = [
        '<?xml version="1.0"?>',
        *design_comment(design, "pkm.describe.mjcf_gen"),
        "     Loop closure C: equality/connect between the sites at C of links AC and BC. -->",
        f'<mujoco model="{desc.name}">',
        '  <compiler angle="radian" autolimits="true"/>',
        '  <option timestep="0.0005" integrator="implicitfast"><flag contact="disable"/></option>',
        "  <custom>",
        f"    <text name=\"pkm_design\" data='{json.dumps(design.as_dict())}'/>",
        "  </custom>",
        "  <asset>",
    ]
    for mat, rgba in MATERIALS.items():
        w.append(f'    <material name="{mat}" rgba="{_v(*rgba)}"/>')
    w += ["  </asset>", "  <worldbody>"]
    w += _body(desc, "base_link", 2)
    a, b = desc.closure
    w += [
        "  </worldbody>",
        "  <equality>",
        f'    <connect name="C" site1="{a}_site" site2="{b}_site" solref="0.0005 1" solimp="0.99 0.9999 0.001"/>',
        "  </equality>",
        "  <actuator>",
    ]
    for j in desc.joints:
        if j.name in desc.actuated:
            lo, hi = cast(tuple, j.limits)[:2]  # describe() gives every joint its limits
            w.append(
                f'    <position name="act_{j.name}" joint="{j.name}" kp="{fmt_float(kp)}" kv="{fmt_float(kv)}" '
                f'ctrlrange="{fmt_float(lo)} {fmt_float(hi)}"/>'
            )
    w += ["  </actuator>", "</mujoco>"]
    return "\n".join(w) + "\n"


def write_mjcf(design: Design, out_dir, name: str | None = None) -> Path:
    """Write ``<name>.xml`` (MJCF) into ``out_dir`` (must exist); returns its path."""
    name = name or default_name(design)
    p = Path(out_dir) / f"{name}.xml"
    p.write_text(mjcf_text(design, name))
    return p
