"""Checks of URDF and MJCF text before Pinocchio (URDF) or MuJoCo (MJCF) parses it.

Pinocchio's parsers crash or misread some inputs instead of refusing them: a
5000-link chain segfaults the URDF parser, a 500-joint chain makes ``createData``
allocate gigabytes, ``pos="nan 0 0"`` or ``"abc"`` load as garbage placements,
NaN masses become 0, ``<mimic>`` is ignored. This module reads the XML with the
standard library first (no DTD, no entities) and refuses such files with a
:class:`~pkm.errors.ClosureSpecError` naming the element and attribute. The
limits are module constants.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from typing import cast

from pkm.errors import ClosureSpecError
from pkm.util.text import brief

__all__ = [
    "MAX_JOINTS",
    "MAX_MOVABLE",
    "MAX_TREE_DEPTH",
    "MAX_XML_BYTES",
    "MAX_XML_DEPTH",
    "MJCF_NUMBERS",
    "URDF_NUMBERS",
    "UrdfFacts",
    "check_mjcf",
    "check_urdf",
    "parse_xml",
]

#: Largest URDF/MJCF text accepted, bytes.
MAX_XML_BYTES = 20_000_000
#: Deepest XML element nesting accepted (MJCF bodies nest; URDF is about 5 deep).
MAX_XML_DEPTH = 200
#: Longest chain of links from the root accepted (Pinocchio 4.1's URDF parser recurses
#: per link: a 2000-link chain parses, a 5000-link chain segfaults).
MAX_TREE_DEPTH = 1000
#: Most joints of any type (fixed included) in one file.
MAX_JOINTS = 2000
#: Most movable joints in one file (and velocity coordinates nv of the model): Pinocchio
#: 4.1's ``createData`` grows about as nv^3 (measured: nv 100 -> 0.15 GB, 200 -> 0.6 GB,
#: 300 -> 1.8 GB, 500 -> MemoryError under a 4 GB limit).
MAX_MOVABLE = 128

_NUM = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")

#: URDF element -> attribute -> allowed numbers of values.
URDF_NUMBERS = {
    "origin": {"xyz": {3}, "rpy": {3}},
    "axis": {"xyz": {3}},
    "mass": {"value": {1}},
    "inertia": {k: {1} for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "limit": {"lower": {1}, "upper": {1}, "effort": {1}, "velocity": {1}},
    "dynamics": {"damping": {1}, "friction": {1}},
    "box": {"size": {3}},
    "cylinder": {"radius": {1}, "length": {1}},
    "sphere": {"radius": {1}},
    "mesh": {"scale": {3}},
}
#: MJCF element -> attribute -> allowed numbers of values (checked wherever the attribute appears).
MJCF_NUMBERS = {
    "pos": {3},
    "quat": {4},
    "axisangle": {4},
    "euler": {3},
    "xyaxes": {6},
    "zaxis": {3},
    "axis": {3},
    "range": {2},
    "mass": {1},
    "diaginertia": {3},
    "fullinertia": {6},
    "size": {1, 2, 3},
    "fromto": {6},
    "stiffness": {1},
    "springref": {1},
    "ref": {1},
    "damping": {1},
    "armature": {1},
    "frictionloss": {1},
    "gear": {1, 2, 3, 4, 5, 6},
    "ctrlrange": {2},
    "anchor": {3},
    "relpose": {7},
    "density": {1},
    "scale": {3},
}
_MJCF_SKIP = {"numeric", "text", "tuple", "key"}  # free-form data


def _numbers(text: str, where: str, counts: set[int]) -> list[float]:
    toks = text.split()
    if len(toks) not in counts:
        want = " or ".join(str(c) for c in sorted(counts))
        raise ClosureSpecError(f"{where} must have {want} number(s), got {brief(text, 60)}")
    out = []
    for t in toks:
        if not _NUM.match(t):
            raise ClosureSpecError(f"{where} has {brief(t, 40)}, not a number")
        v = float(t)
        if not math.isfinite(v):
            raise ClosureSpecError(f"{where} has {brief(t, 40)}, not a finite number")
        out.append(v)
    return out


def parse_xml(text: str, source: str) -> ET.Element:
    """Parse XML text with the size, nesting-depth and no-DTD guards.

    Raises:
        ClosureSpecError: larger than :data:`MAX_XML_BYTES`, nested deeper than
            :data:`MAX_XML_DEPTH`, a DOCTYPE/ENTITY declaration, or not well-formed.
    """
    if len(text) > MAX_XML_BYTES:
        raise ClosureSpecError(f"{source}: XML larger than {MAX_XML_BYTES} bytes")
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        raise ClosureSpecError(f"{source}: DOCTYPE and entity declarations are not supported")
    parser: ET.XMLPullParser[ET.Element] = ET.XMLPullParser(events=("start", "end"))
    depth = 0
    root: ET.Element | None = None
    try:
        for i in range(0, len(text), 1 << 16):
            parser.feed(text[i : i + (1 << 16)])
            # "start" and "end" events carry the element (other event kinds are not requested)
            for ev, el in cast("Iterator[tuple[str, ET.Element]]", parser.read_events()):
                if ev == "start":
                    depth += 1
                    root = el if root is None else root
                    if depth > MAX_XML_DEPTH:
                        raise ClosureSpecError(
                            f"{source}: XML nested deeper than {MAX_XML_DEPTH} elements (at <{brief(el.tag, 40)}>)"
                        )
                else:
                    depth -= 1
        parser.close()
        for _ in parser.read_events():
            pass
    except ET.ParseError as exc:
        raise ClosureSpecError(f"{source}: not well-formed XML: {exc}") from None
    if root is None:
        raise ClosureSpecError(f"{source}: empty XML document")
    return root


@dataclass(frozen=True)
class UrdfFacts:
    """What the loader needs to know of a URDF beyond Pinocchio's model.

    Attributes:
        fixed_joints: Names of the ``fixed`` joints (they are frames, not joints, in Pinocchio).
        unlimited: Names of revolute/prismatic joints whose ``<limit>`` has neither
            ``lower`` nor ``upper`` (URDF reads [0, 0]; the files mean "no limit").
        link_frames: Link names (body frames).
    """

    fixed_joints: frozenset
    unlimited: frozenset
    link_frames: frozenset


def _unique(names, kind: str, source: str) -> None:
    seen = set()
    for n in names:
        if not n:
            raise ClosureSpecError(f"{source}: a <{kind}> without a name")
        if n in seen:
            raise ClosureSpecError(f"{source}: two <{kind}> elements named {brief(n, 60)}")
        seen.add(n)


def check_urdf(root: ET.Element, source: str) -> UrdfFacts:
    """Check a parsed URDF before Pinocchio reads it.

    Raises:
        ClosureSpecError: root is not ``<robot>``; a numeric attribute is not finite
            numbers of the right count (names element and attribute); a ``<mimic>``
            joint; no link, unnamed or duplicate links/joints, a joint naming a missing
            link, not exactly one root link, a loop of links; more than
            :data:`MAX_JOINTS` joints or :data:`MAX_MOVABLE` movable ones; a chain deeper than
            :data:`MAX_TREE_DEPTH` links; a link with two parents.
    """
    if root.tag != "robot":
        raise ClosureSpecError(f"{source}: a URDF's root element must be <robot>, got {brief(root.tag, 40)}")
    joints = root.findall("joint")
    if len(joints) > MAX_JOINTS:
        raise ClosureSpecError(f"{source}: {len(joints)} joints; at most {MAX_JOINTS} are supported")
    movable = sum(1 for j in joints if j.get("type") != "fixed")
    if movable > MAX_MOVABLE:
        raise ClosureSpecError(f"{source}: {movable} movable joints; at most {MAX_MOVABLE} are supported")
    for top in root:  # <link>, <joint>, ...: the owner named in messages
        owner = f"{top.tag} {brief(top.get('name', ''), 60)}"
        for el in top.iter():
            for attr, counts in URDF_NUMBERS.get(el.tag, {}).items():
                v = el.get(attr)
                if v is not None:
                    _numbers(v, f"{source}: <{el.tag} {attr}> of {owner}", counts)
    link_names = [el.get("name", "") for el in root.findall("link")]  # "" is refused as unnamed
    if not link_names:
        raise ClosureSpecError(f"{source}: a URDF needs at least one <link>")
    _unique(link_names, "link", source)
    _unique([j.get("name") for j in joints], "joint", source)
    known = set(link_names)
    fixed, unlimited, parent_of = set(), set(), {}
    for j in joints:
        name = j.get("name", "")
        for end in ("parent", "child"):
            e = j.find(end)
            if e is None or e.get("link") not in known:
                got = "none" if e is None else brief(e.get("link"), 60)
                raise ClosureSpecError(
                    f"{source}: joint {brief(name, 60)}: {end} link {got} is not a <link> of the file"
                )
        mimic = j.find("mimic")
        if mimic is not None:
            raise ClosureSpecError(
                f"{source}: mimic joints are not supported: joint {brief(name, 60)} "
                f"mimics {brief(mimic.get('joint'), 60)}"
            )
        jt = j.get("type", "")
        if jt == "fixed":
            fixed.add(name)
        lim = j.find("limit")
        if (
            jt in ("revolute", "prismatic")
            and lim is not None
            and lim.get("lower") is None
            and lim.get("upper") is None
        ):
            unlimited.add(name)
        p, c = j.find("parent"), j.find("child")
        if p is not None and c is not None:
            child = c.get("link")
            if child in parent_of:
                raise ClosureSpecError(f"{source}: link {brief(child, 60)} has two parent joints")
            parent_of[child] = p.get("link")
    depth: dict = {}
    for start in parent_of:
        chain, node, seen = [], start, set()
        while node in parent_of and node not in depth:
            if node in seen:
                raise ClosureSpecError(
                    f"{source}: the joints make a loop of links through {brief(node, 60)}; a URDF is a tree "
                    "(write loop closures in the closure sidecar)"
                )
            seen.add(node)
            chain.append(node)
            if len(chain) > MAX_TREE_DEPTH:
                raise ClosureSpecError(
                    f"{source}: a chain of more than {MAX_TREE_DEPTH} links through {brief(start, 60)}; "
                    f"at most {MAX_TREE_DEPTH} are supported"
                )
            node = parent_of[node]
        d = depth.get(node, 0)
        for n in reversed(chain):
            d += 1
            depth[n] = d
            if d > MAX_TREE_DEPTH:
                raise ClosureSpecError(
                    f"{source}: a chain of more than {MAX_TREE_DEPTH} links; at most {MAX_TREE_DEPTH} are supported"
                )
    roots = sorted(known - set(parent_of))
    if len(roots) != 1:
        shown = ", ".join(brief(r, 40) for r in roots[:4])
        raise ClosureSpecError(f"{source}: a URDF tree has one root link; this one has {len(roots)}: {shown}")
    return UrdfFacts(frozenset(fixed), frozenset(unlimited), frozenset(known))


#: MJCF elements of a body that hold no elements of their own
_MJCF_LEAVES = frozenset({"joint", "freejoint", "geom", "site", "inertial", "camera", "light"})


def check_mjcf(root: ET.Element, source: str) -> None:
    """Check a parsed MJCF before Pinocchio reads it.

    Raises:
        ClosureSpecError: root is not ``<mujoco>``; a numeric attribute (``pos``,
            ``quat``, ``mass``, ``range``, ...) is not finite numbers of the right
            count (names element and attribute); more than :data:`MAX_MOVABLE`
            joints; a ``<equality><joint>`` coupling (not supported); a
            ``<connect>``/``<weld>`` naming a body or site that the file does not
            define (files without ``<include>``), or a joint/geom/site/inertial holding
            elements. MuJoCo's compiler (:mod:`pkm.core.mjcf`) checks the rest.
    """
    if root.tag != "mujoco":
        raise ClosureSpecError(f"{source}: an MJCF's root element must be <mujoco>, got {brief(root.tag, 40)}")
    n = 0
    for el in root.iter():
        if el.tag in ("joint", "freejoint"):
            n += 1
        if el.tag in _MJCF_SKIP:
            continue
        for attr, counts in MJCF_NUMBERS.items():
            v = el.get(attr)
            if v is not None:
                owner = el.get("name") or el.get("joint") or ""
                _numbers(v, f"{source}: <{el.tag}{' ' + brief(owner, 60) if owner else ''}> attribute '{attr}'", counts)
    if n > MAX_MOVABLE:
        raise ClosureSpecError(f"{source}: {n} joints; at most {MAX_MOVABLE} are supported")
    for eq in root.iter("equality"):
        for c in eq.findall("joint"):
            raise ClosureSpecError(
                f"{source}: mimic joints are not supported: joint {brief(c.get('joint1'), 60)} "
                f"mimics {brief(c.get('joint2'), 60)} (<equality><joint>)"
            )
    for wb in root.iter("worldbody"):
        for el in wb.iter():
            if el.tag in _MJCF_LEAVES and len(el):
                raise ClosureSpecError(
                    f"{source}: <{el.tag} {brief(el.get('name') or '', 60)}> holds <{el[0].tag}>; "
                    f"<{el.tag}> elements of a body hold no elements"
                )
    if any(True for _ in root.iter("include")):
        return  # names may live in the included files: MuJoCo's compiler checks them (pkm.core.mjcf)
    bodies = {b.get("name") for b in root.iter("body")} | {"world"}
    sites = {b.get("name") for b in root.iter("site")}
    for eq in root.iter("equality"):
        for c in list(eq.findall("connect")) + list(eq.findall("weld")):
            for attr, names, what in (
                ("body1", bodies, "body"),
                ("body2", bodies, "body"),
                ("site1", sites, "site"),
                ("site2", sites, "site"),
            ):
                v = c.get(attr)
                if v is not None and v not in names:
                    raise ClosureSpecError(
                        f"{source}: <equality><{c.tag}> attribute '{attr}' names no {what} of this file: {brief(v, 60)}"
                    )
