"""Project-owned MJCF fixtures of the forms Pinocchio's MJCF parser misreads, and
under-actuated / unclosable robots (URDF + sidecar), written by the tests.

Every MJCF here is a closed four-bar (crank motor ``crank``, coupler, rocker, closed by
a ``<connect>`` whose second anchor MuJoCo computes at qpos0, so the loop closes at
qpos0 by MuJoCo's definition), written in one of the forms of the issue:

- ``defaults``: three top-level ``<default>`` blocks, the classes used across them
  (a hinge ``pos`` and ``axis`` from a class of the second block);
- ``static_root``: a top-level body without joints, with ``pos`` and ``quat``, holding
  the mechanism, and a second top-level body;
- ``include``: the mechanism's bodies and the equality in two included files;
- ``frame``: the bodies inside a ``<frame>`` with ``pos`` and ``axisangle``;
- ``euler``: ``compiler angle="radian" eulerseq="ZYX"``, ``euler``, ``xyaxes`` and
  ``zaxis`` orientations, a hinge ``ref``;
- ``floating``: a free-flyer root (``<freejoint>``) whose body pose only sets qpos0;
- ``sites_weld``: a ``<connect>`` on sites and a spatial crank-rod-rocker with a
  ball joint (an idle spin) and an extra ``<weld>`` with ``relpose``.

:func:`write` puts a fixture (and its included files) into a folder.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["MJCF", "write"]

_IN = '<inertial pos="0.05 0 0" mass="0.1" diaginertia="1e-3 2e-3 3e-3"/>'


def _fourbar(joint: str = 'type="hinge" axis="0 0 1"', crank_pos: str = "0 0 0", extra: str = "") -> str:
    """The four-bar's bodies (crank at the mechanism origin, rocker pivot at (0.6, 0, 0))."""
    return f"""
      <body name="crank" pos="{crank_pos}">
        <joint name="crank" {joint}/>
        {_IN}
        <body name="coupler" pos="0.2 0 0" euler="0 0 60">
          <joint name="c1" {joint}/>
          {_IN}
          <site name="coupler_end" pos="0.5 0 0"/>
        </body>
      </body>
      <body name="rocker" pos="0.6 0 0">
        <joint name="rocker" {joint}/>
        {_IN}
      </body>{extra}"""


_EQ = '<equality><connect body1="coupler" body2="rocker" anchor="0.5 0 0"/></equality>'
_ACT = '<actuator><motor joint="crank"/></actuator>'


def _doc(body: str, head: str = "", eq: str = _EQ, act: str = _ACT) -> str:
    return f'<mujoco model="fixture">{head}\n  <worldbody>{body}\n  </worldbody>\n  {eq}\n  {act}\n</mujoco>\n'


DEFAULTS = _doc(
    f"""
    <body name="root" pos="0.1 0.2 0.3" childclass="other">{_fourbar(joint='class="pinned"')}
    </body>""",
    head="""
  <default><geom size="0.01"/></default>
  <default><default class="spin"><joint type="hinge" axis="1 0 0"/>
    <default class="pinned"><joint pos="0.03 0.02 0.01" axis="0 0 -1"/></default></default></default>
  <default><default class="other"><joint type="slide" damping="1"/></default></default>""",
)

STATIC_ROOT = _doc(
    f"""
    <body name="stand" pos="1 3 3" quat="0.8 0.2 0.5 0.2">{_fourbar()}
    </body>
    <body name="table" pos="0.5 -0.5 0.1" euler="30 0 0"><site name="table_mark" pos="0.1 0 0"/></body>""",
)

INCLUDE_PARTS = {
    "parts/bodies.xml": f'<mujoco><worldbody><body name="mech" pos="0 0 0.5" zaxis="0 1 1">{_fourbar()}'
    "</body></worldbody></mujoco>\n",
    "parts/closure.xml": f"<mujoco>{_EQ}</mujoco>\n",
}
INCLUDE = (
    '<mujoco model="fixture">\n  <include file="parts/bodies.xml"/>\n  <include file="parts/closure.xml"/>\n'
    f"  {_ACT}\n</mujoco>\n"
)

FRAME = _doc(
    f"""
    <frame pos="0.3 0.1 0.2" axisangle="1 1 0 40">
      <body name="mech" pos="0 0 0.1">{_fourbar()}
      </body>
    </frame>""",
)

EULER = _doc(
    f"""
    <body name="mech" pos="0 0 0.2" euler="0.3 0.5 0.7">
      <body name="tilt" xyaxes="0 1 0 -1 0 1">{
        _fourbar(joint='type="hinge" axis="0 0 1" ref="0.25"').replace(
            'euler="0 0 60"', 'euler="1.0471975511965976 0 0"'
        )
    }
      </body>
    </body>""",
    head='\n  <compiler angle="radian" eulerseq="ZYX"/>',
)

SITES_WELD = _doc(
    f"""
    <body name="base" pos="0 0 0.1" euler="10 20 30">
      <body name="crank">
        <joint name="crank" type="hinge" axis="0 0 1"/>
        {_IN}
        <body name="rod" pos="0.1 0 0">
          <joint name="rod_ball" type="ball"/>
          {_IN}
          <body name="rod_tip" pos="0.05 0.4 0.15"><site name="rod_end"/></body>
        </body>
      </body>
      <body name="rocker" pos="0.2 0.35 0.1">
        <joint name="rocker" type="hinge" axis="1 0 0"/>
        {_IN}
        <site name="rocker_tip" pos="-0.05 0.05 0.05" quat="1 0 0 0"/>
      </body>
      <body name="mount" pos="0.3 0 0"/>
      <body name="slider" pos="0.3 0.2 0">
        <joint name="slide" type="slide" axis="0 1 0"/>
        {_IN}
      </body>
    </body>""",
    eq='<equality><connect site1="rod_end" site2="rocker_tip"/>'
    '<weld body1="mount" body2="slider" relpose="0 0.22 0 1 0 0 0" anchor="0 0.02 0"/></equality>',
    act='<actuator><motor joint="crank"/></actuator>',
)

FLOATING = _doc(
    f"""
    <body name="pelvis" pos="0.3 0.2 1" quat="0.9 0.1 0.3 0.2">
      <freejoint name="root"/>
      {_IN}
      <body name="mech" pos="0.05 0 -0.1" euler="0 90 0">{_fourbar()}
      </body>
    </body>""",
)

#: fixture name -> (main file text, {relative path: text of an included file})
MJCF = {
    "defaults": (DEFAULTS, {}),
    "static_root": (STATIC_ROOT, {}),
    "include": (INCLUDE, INCLUDE_PARTS),
    "frame": (FRAME, {}),
    "euler": (EULER, {}),
    "sites_weld": (SITES_WELD, {}),
    "floating": (FLOATING, {}),
}


def write(folder: Path, name: str) -> Path:
    """Write the fixture ``name`` (and its included files) into folder; the main file's path."""
    text, parts = MJCF[name]
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for rel, t in parts.items():
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        (folder / rel).write_text(t, encoding="utf-8")
    p = folder / f"{name}.xml"
    p.write_text(text, encoding="utf-8")
    return p
