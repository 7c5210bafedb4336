"""Project-owned closed-loop fixtures (plain URDF + sidecar, or MJCF), written by the tests.

Each builder returns the file texts; :func:`write` puts them in a folder. Numbers in m
and rad. Joint limits written without lower/upper (URDF reads [0, 0]) mean "no limit".

- ``coaxial_fivebar``: a planar five-bar whose two distal links end in revolute
  joints about z at the tips, the two tip bodies welded by a '6d' closure: a '6d'
  closure on a planar loop (3 of its 6 rows redundant) and an idle motion (the
  welded tip body spins about the two coaxial joints). nv 6, mobility 3, motors 2, idle 1.
- ``rssr``: a spatial crank-rod-rocker; the rod hangs from the crank by a ball made
  of three revolutes (x, y, z) and meets the rocker tip by a '3d' closure: the rod
  spins idly about its own axis. nv 5, mobility 2, motor 1, idle 1.
- ``gap_fivebar``: the bundled five-bar with the second tip lifted 0.1 m out of the
  plane: it never closes (the z row of the residual stays 0.1 m).
- ``far_fivebar``: a five-bar whose bases are 5 m apart with 1.4 m arms: it never closes.
- ``floating_fourbar_mjcf``: MJCF, a free-flyer base carrying a four-bar closed by a
  ``<connect>``; one motor.
- ``floating_leg_mjcf``: MJCF after Pinocchio's closed_chain.xml idea: a free-flyer
  pelvis, a thigh-shin leg and a crank whose push rod hangs from a ball joint and is
  connected to the shin: nv 6 + 6, mobility 3, motors 2, idle 1 (the rod's spin).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

__all__ = [
    "coaxial_fivebar",
    "far_fivebar",
    "floating_fourbar_mjcf",
    "floating_leg_mjcf",
    "gap_fivebar",
    "rssr",
    "write",
]


def _link(name: str) -> str:
    return (
        f'  <link name="{name}"><inertial><mass value="0.1"/><origin xyz="0 0 0"/>'
        f'<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1), limits=None) -> str:
    """URDF text of one joint (m, rad); limits (lower, upper) or None (no range)."""
    f = lambda v: " ".join(repr(float(x)) for x in v)  # noqa: E731
    lim = ""
    if kind != "fixed":
        lim = (
            '<limit effort="1" velocity="1"/>'
            if limits is None
            else f'<limit lower="{limits[0]!r}" upper="{limits[1]!r}" effort="1" velocity="1"/>'
        )
    ax = f'<axis xyz="{f(axis)}"/>' if kind != "fixed" else ""
    return (
        f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{f(xyz)}" rpy="{f(rpy)}"/>{ax}{lim}</joint>'
    )


def skew_joints() -> list[str]:
    """The joints of the lane tests' skew robot (pkm.core.native): motors ``ja`` (revolute about
    an unaligned axis) and ``jd``, a prismatic joint along an unaligned axis, revolutes about x
    and y, rotated placements, and the fixed frame ``tool`` on ``c``; links base_link, a-e, tool."""
    return [
        _joint("ja", "revolute", "base_link", "a", (0.1, 0.2, 0.3), (0.3, -0.2, 0.5), axis=(0.6, 0, 0.8)),
        _joint("jb", "prismatic", "a", "b", (0.4, 0, 0), (0.1, 0.7, -0.4), axis=(0, 0.6, 0.8), limits=(-1, 1)),
        _joint("jc", "revolute", "b", "c", (0, 0.3, 0), (0.2, 0.0, 0.1), axis=(1, 0, 0)),
        _joint("jtool", "fixed", "c", "tool", (0.2, 0.1, -0.05), (0.4, 0.3, 0.2)),
        _joint("jd", "revolute", "base_link", "d", (0.5, 0, 0)),
        _joint("je", "revolute", "d", "e", (0.3, 0, 0), (0.0, 0.2, 0.0), axis=(0, 1, 0)),
    ]


def _robot(name: str, parts: list[str]) -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(parts) + "\n</robot>\n"


def coaxial_fivebar(d: float = 0.5, l1: float = 0.6, l2: float = 0.8) -> tuple[str, dict]:
    """URDF and sidecar of the coaxial five-bar ('6d' closure of end_1 and end_2)."""
    parts = [_link("base_link")]
    for i, x in ((1, -d / 2), (2, d / 2)):
        parts += [
            _link(f"prox_{i}"),
            _link(f"dist_{i}"),
            _link(f"end_{i}"),
            _joint(f"q{i}", "revolute", "base_link", f"prox_{i}", (x, 0, 0)),
            _joint(f"p{i}", "revolute", f"prox_{i}", f"dist_{i}", (l1, 0, 0)),
            _joint(f"e{i}", "revolute", f"dist_{i}", f"end_{i}", (l2, 0, 0)),
        ]
    side = {"closed_loop": [["end_1", "end_2"]], "type": ["6d"], "name_mot": ["q1", "q2"]}
    return _robot("coaxial_fivebar", parts), side


def rssr(rocker_limits=None) -> tuple[str, dict]:
    """URDF and sidecar of the crank-rod-rocker (crank 0.1 about z at the origin, rod
    0.45 from a 3-revolute ball at the crank tip, rocker 0.15 about x at (0.4, 0, 0.2))."""
    parts = [_link(n) for n in ("base_link", "crank", "ball_1", "ball_2", "rod", "rod_end", "rocker", "rocker_tip")]
    parts += [
        _joint("crank_joint", "revolute", "base_link", "crank"),
        _joint("s_x", "revolute", "crank", "ball_1", (0.1, 0, 0), axis=(1, 0, 0)),
        _joint("s_y", "revolute", "ball_1", "ball_2", axis=(0, 1, 0)),
        _joint("s_z", "revolute", "ball_2", "rod", axis=(0, 0, 1)),
        _joint("rod_end_joint", "fixed", "rod", "rod_end", (0.45, 0, 0)),
        _joint("rocker_joint", "revolute", "base_link", "rocker", (0.4, 0, 0.2), axis=(1, 0, 0), limits=rocker_limits),
        _joint("rocker_tip_joint", "fixed", "rocker", "rocker_tip", (0, 0, 0.15)),
    ]
    side = {"closed_loop": [["rod_end", "rocker_tip"]], "type": ["3d"], "name_mot": ["crank_joint"]}
    return _robot("rssr", parts), side


def _fivebar_3d(name: str, d: float, l1: float, l2: float, lift: float) -> tuple[str, dict]:
    parts = [_link("base_link")]
    for i, x in ((1, -d / 2), (2, d / 2)):
        tip = "tool" if i == 1 else "tip_2"
        parts += [
            _link(f"prox_{i}"),
            _link(f"dist_{i}"),
            _link(tip),
            _joint(f"q{i}", "revolute", "base_link", f"prox_{i}", (x, 0, 0), limits=(-math.pi, math.pi)),
            _joint(f"p{i}", "revolute", f"prox_{i}", f"dist_{i}", (l1, 0, 0), limits=(-math.pi, math.pi)),
            _joint(f"joint_{tip}", "fixed", f"dist_{i}", tip, (l2, 0, lift if i == 2 else 0.0)),
        ]
    side = {"closed_loop": [["tool", "tip_2"]], "type": ["3d"], "name_mot": ["q1", "q2"]}
    return _robot(name, parts), side


def gap_fivebar() -> tuple[str, dict]:
    """The bundled five-bar's geometry (d 0.5, l1 0.6, l2 0.8) with tip_2 0.1 m above the plane."""
    return _fivebar_3d("gap_fivebar", 0.5, 0.6, 0.8, 0.1)


def far_fivebar() -> tuple[str, dict]:
    """A five-bar whose bases are 5 m apart, arms 0.6 + 0.8 m: never closes."""
    return _fivebar_3d("far_fivebar", 5.0, 0.6, 0.8, 0.0)


_INERTIAL = '<inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-3"/>'


def floating_fourbar_mjcf() -> str:
    """MJCF: free-flyer base; crank 0.2 (motor), coupler to (0.5, 0.4) and a rocker
    pivoting at (0.6, 0, 0), closed by a connect (anchor closed in qpos0)."""
    return f"""<mujoco model="floating_fourbar">
  <worldbody>
    <body name="base" pos="0 0 1">
      <freejoint name="root"/>
      {_INERTIAL}
      <body name="crank" pos="0 0 0">
        <joint name="j_crank" type="hinge" axis="0 0 1"/>
        {_INERTIAL}
        <body name="coupler" pos="0.2 0 0">
          <joint name="j_coupler" type="hinge" axis="0 0 1"/>
          {_INERTIAL}
          <body name="coupler_end" pos="0.3 0.4 0">{_INERTIAL}</body>
        </body>
      </body>
      <body name="rocker" pos="0.6 0 0">
        <joint name="j_rocker" type="hinge" axis="0 0 1"/>
        {_INERTIAL}
      </body>
    </body>
  </worldbody>
  <equality><connect body1="coupler" body2="rocker" anchor="0.3 0.4 0"/></equality>
  <actuator><motor joint="j_crank"/></actuator>
</mujoco>
"""


def floating_leg_mjcf() -> str:
    """MJCF: free-flyer pelvis; thigh (motor, hinge y) and shin (hinge y) of 0.4 m; a
    crank (motor, hinge y) at (0.1, 0, 0) whose 0.45 m push rod hangs from a ball
    joint at (0.2, 0, 0) and is connected to the shin at its lower end."""
    return f"""<mujoco model="floating_leg">
  <worldbody>
    <body name="pelvis" pos="0 0 1">
      <freejoint name="root"/>
      {_INERTIAL}
      <body name="thigh" pos="0 0 0">
        <joint name="hip" type="hinge" axis="0 1 0"/>
        {_INERTIAL}
        <body name="shin" pos="0 0 -0.4">
          <joint name="knee" type="hinge" axis="0 1 0"/>
          {_INERTIAL}
          <body name="foot" pos="0 0 -0.4">{_INERTIAL}</body>
        </body>
      </body>
      <body name="crank" pos="0.1 0 0">
        <joint name="crank_hinge" type="hinge" axis="0 1 0"/>
        {_INERTIAL}
        <body name="rod" pos="0.1 0 0">
          <joint name="rod_ball" type="ball"/>
          {_INERTIAL}
        </body>
      </body>
    </body>
  </worldbody>
  <equality><connect body1="rod" body2="shin" anchor="0 0 -0.45"/></equality>
  <actuator><motor joint="hip"/><motor joint="crank_hinge"/></actuator>
</mujoco>
"""


def write(folder: Path, name: str, urdf: str, sidecar: dict | None = None) -> Path:
    """Write ``name.urdf`` (and ``name.closures.yaml``) or ``name.xml`` into folder; the path."""
    import yaml

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if sidecar is None:
        p = folder / f"{name}.xml"
        p.write_text(urdf, encoding="utf-8")
        return p
    p = folder / f"{name}.urdf"
    p.write_text(urdf, encoding="utf-8")
    (folder / f"{name}.closures.yaml").write_text(yaml.safe_dump(sidecar), encoding="utf-8")
    return p


def load(folder: Path, name: str, *args):
    """Write the fixture ``name`` (built with ``args``) into folder and load it with
    ``pkm.load``, its expected warnings (idle motions) silenced."""
    import warnings

    import pkm
    from pkm.errors import PkmWarning

    if name.endswith("_mjcf"):
        p = write(folder, name, globals()[name]())
    else:
        urdf, side = globals()[name](*args)
        p = write(folder, name, urdf, side)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PkmWarning)
        return pkm.load(p)


def lifted(urdf: str, joint: str, dz: float) -> str:
    """The URDF with the origin of ``joint`` raised by dz (m)."""
    pat = re.compile(rf'(<joint name="{re.escape(joint)}".*?<origin xyz=")([^"]+)(")', re.S)

    def sub(m):
        x, y, z = (float(v) for v in m.group(2).split())
        return f"{m.group(1)}{x!r} {y!r} {z + dz!r}{m.group(3)}"

    return pat.sub(sub, urdf, count=1)
