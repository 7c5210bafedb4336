"""Closure sidecars: parse the community YAML format and build Pinocchio constraints.

The format (Gepetto example-parallel-robots; "Extended URDF", Batto et al. 2025)
sits beside an unchanged URDF::

    closed_loop: [[frameA, frameB], ...]   # frame names in the URDF
    type: ['3d', ...]                      # '3d' point or '6d' rigid closure, per pair
    name_mot: [joint names of the actuators]

This package adds an optional ``design`` mapping (the paper machine's design
parameters, see :class:`pkm.paper.design.Design`); other tools ignore it.

'3d' closures become ``pin.PointAnchorConstraintModel`` and '6d' ones
``pin.FrameAnchorConstraintModel``: their Jacobians are +d(residual)/dq.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin
import yaml

from pkm.paper.design import Design
from pkm.errors import ClosureSpecError, PkmError

__all__ = ["ClosureSpec", "build_constraint_models", "parse_sidecar", "sidecar_for"]

_TYPES = ("3d", "6d")


@dataclass(frozen=True)
class ClosureSpec:
    """A parsed closure sidecar.

    Attributes:
        pairs: Frame-name pairs closed by a constraint.
        types: '3d' or '6d' per pair.
        actuated: Actuated joint names (``name_mot``), in order.
        design: The paper machine's design when the sidecar carries one.
        source: Where the sidecar came from (for messages).
    """

    pairs: tuple[tuple[str, str], ...]
    types: tuple[str, ...]
    actuated: tuple[str, ...]
    design: Design | None = None
    source: str = "<dict>"


def sidecar_for(urdf_path: Path) -> Path | None:
    """``X.closures.yaml`` beside ``X.urdf``, if it exists."""
    p = Path(urdf_path)
    cand = p.with_name(p.stem + ".closures.yaml")
    return cand if cand.is_file() else None


def _names(value, key: str, source: str) -> list[str]:
    if not isinstance(value, list):
        raise ClosureSpecError(f"{source}: '{key}' must be a list, got {type(value).__name__}")
    for i, v in enumerate(value):
        if not isinstance(v, str) or not v:
            raise ClosureSpecError(f"{source}: {key}[{i}] must be a non-empty name, got {v!r}")
    return list(value)


def parse_sidecar(doc, source: str = "<dict>") -> ClosureSpec:
    """Parse a sidecar given as a mapping, YAML text or a file path.

    Raises:
        ClosureSpecError: malformed YAML, missing keys, lists of unequal length,
            unknown closure type, duplicate names; the message names the entry.
    """
    if isinstance(doc, Path) or (isinstance(doc, str) and "\n" not in doc and doc.endswith((".yaml", ".yml"))):
        path = Path(doc)
        source = str(path)
        try:
            doc = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ClosureSpecError(f"{source}: cannot read closure sidecar: {exc}") from None
    if isinstance(doc, (str, bytes)):
        try:
            doc = yaml.safe_load(doc)
        except yaml.YAMLError as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ClosureSpecError(f"{source}: malformed YAML: {first}") from None
    if not isinstance(doc, dict):
        raise ClosureSpecError(f"{source}: a closure sidecar must be a mapping, got {type(doc).__name__}")
    for key in ("closed_loop", "type", "name_mot"):
        if key not in doc:
            raise ClosureSpecError(f"{source}: missing key '{key}'")
    loops = doc["closed_loop"]
    if not isinstance(loops, list):
        raise ClosureSpecError(f"{source}: 'closed_loop' must be a list of frame pairs")
    pairs = []
    for i, pair in enumerate(loops):
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(x, str) and x for x in pair)):
            raise ClosureSpecError(f"{source}: closed_loop[{i}] must be a pair of frame names, got {pair!r}")
        if pair[0] == pair[1]:
            raise ClosureSpecError(f"{source}: closed_loop[{i}] closes frame '{pair[0]}' on itself")
        pairs.append((pair[0], pair[1]))
    types = _names(doc["type"], "type", source)
    if len(types) != len(pairs):
        raise ClosureSpecError(
            f"{source}: 'type' has {len(types)} entries but 'closed_loop' has {len(pairs)}"
        )
    for i, t in enumerate(types):
        if t.lower() not in _TYPES:
            raise ClosureSpecError(f"{source}: type[{i}] = {t!r} is not one of '3d', '6d'")
    types = [t.lower() for t in types]
    act = _names(doc["name_mot"], "name_mot", source)
    if len(set(act)) != len(act):
        dup = next(a for a in act if act.count(a) > 1)
        raise ClosureSpecError(f"{source}: name_mot lists joint '{dup}' twice")
    design = None
    if doc.get("design") is not None:
        if not isinstance(doc["design"], dict):
            raise ClosureSpecError(f"{source}: 'design' must be a mapping")
        try:
            design = Design.from_dict(doc["design"])
        except PkmError as exc:
            raise ClosureSpecError(f"{source}: design: {exc}") from None
    return ClosureSpec(tuple(pairs), tuple(types), tuple(act), design, source)


def build_constraint_models(model: pin.Model, spec: ClosureSpec) -> tuple:
    """Pinocchio constraint models for the closures of ``spec`` on ``model``.

    Raises:
        ClosureSpecError: a frame or an actuated joint is not in the model, or an
            actuated joint is not a 1-dof joint.
    """
    out = []
    for i, ((fa, fb), t) in enumerate(zip(spec.pairs, spec.types)):
        ids = []
        for f in (fa, fb):
            if not model.existFrame(f):
                raise ClosureSpecError(f"{spec.source}: closed_loop[{i}] names unknown frame '{f}'")
            n = sum(1 for fr in model.frames if fr.name == f)
            if n > 1:
                raise ClosureSpecError(f"{spec.source}: closed_loop[{i}]: frame name '{f}' is ambiguous ({n} frames)")
            ids.append(model.getFrameId(f))
        fa_, fb_ = (model.frames[k] for k in ids)
        if fa_.parentJoint == fb_.parentJoint:
            raise ClosureSpecError(
                f"{spec.source}: closed_loop[{i}]: frames '{fa}' and '{fb}' are on the same body"
            )
        cls = pin.PointAnchorConstraintModel if t == "3d" else pin.FrameAnchorConstraintModel
        cm = cls(model, fa_.parentJoint, fa_.placement, fb_.parentJoint, fb_.placement)
        cm.name = f"{fa}={fb}"
        out.append(cm)
    for j in spec.actuated:
        if not model.existJointName(j):
            raise ClosureSpecError(f"{spec.source}: name_mot names unknown joint '{j}'")
        jm = model.joints[model.getJointId(j)]
        if jm.nq != 1 or jm.nv != 1:
            raise ClosureSpecError(
                f"{spec.source}: actuated joint '{j}' must be a 1-dof prismatic or revolute joint"
            )
    return tuple(out)
