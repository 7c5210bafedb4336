"""Closure sidecars: parse the community YAML format and build Pinocchio constraints.

The format (Gepetto example-parallel-robots; "Extended URDF", Batto et al. 2025)
sits beside an unchanged URDF::

    closed_loop: [[frameA, frameB], ...]   # frame names in the URDF
    type: ['3d', ...]                      # '3d' point or '6d' rigid closure, per pair (any case)
    name_mot: [joint names of the actuators]
    joint_name: [URDF joint names]         # optional, same length as joint_type
    joint_type: [SPHERICAL | UJOINT_ab | FIXED, ...]   # a, b in X, Y, Z
    effector: frame            # optional: the default task frame (robot.task)
    reference: frame           # optional: the frame it is measured in (default world)
    rows: x,y                  # optional: its task rows (pkm.core.task.parse_axes spelling)
    home: [values, ...]        # optional: actuator values of robot.home (m or rad)

Other top-level keys are kept unparsed in :attr:`ClosureSpec.extras` (the paper
layer reads its ``design`` there); the core gives them no meaning.

'3d' closures become ``pin.PointAnchorConstraintModel`` and '6d' ones
``pin.FrameAnchorConstraintModel``: their Jacobians are +d(residual)/dq.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import pinocchio as pin
import yaml

from pkm.core.task import parse_axes
from pkm.errors import ClosureSpecError, PkmError
from pkm.util.files import read_text_bounded
from pkm.util.text import brief

__all__ = [
    "CONVERSIONS",
    "MAX_CLOSURES",
    "MAX_CONSTRAINT_ENTRIES",
    "MAX_DEPTH",
    "MAX_SIDECAR_BYTES",
    "ClosureSpec",
    "build_constraint_models",
    "find_frame",
    "parse_sidecar",
    "sidecar_for",
]

_TYPES = ("3d", "6d")
_KNOWN = ("closed_loop", "type", "name_mot", "joint_name", "joint_type", "effector", "reference", "home", "rows")
#: Joint conversions of the format: SPHERICAL, FIXED, UJOINT_ab with a != b in X/Y/Z.
CONVERSIONS = re.compile(r"^(SPHERICAL|FIXED|UJOINT_[XYZ][XYZ])$")
#: Largest sidecar accepted, bytes (the community's files are < 1 kB).
MAX_SIDECAR_BYTES = 1_000_000
#: Most closures, actuators or conversions one sidecar may list.
MAX_ENTRIES = 10_000
#: Most closures one sidecar may list (the published closed-loop robots have at most a few dozen).
MAX_CLOSURES = 1_000
#: Largest constraint Jacobian at load, rows x nv ('3d' closures give 3 rows, '6d' ones 6): the
#: mobility analysis takes SVDs of it. 260 '6d' closures on 128 joints (the limit) load in 8 s on a
#: loaded 2-core machine; 10 000 closures took minutes (and 7 GiB before the thin SVD).
MAX_CONSTRAINT_ENTRIES = 200_000
#: Deepest nesting of lists/mappings in a sidecar (the format needs 2; ``design`` extras a few more).
MAX_DEPTH = 32


@dataclass(frozen=True)
class ClosureSpec:
    """A parsed closure sidecar.

    Attributes:
        pairs: Frame-name pairs closed by a constraint.
        types: '3d' or '6d' per pair (lower case).
        actuated: Actuated joint names (``name_mot``), in order.
        joint_names: URDF joints converted at load time (``joint_name``).
        joint_types: Their conversions (``SPHERICAL``, ``FIXED``, ``UJOINT_ab``; upper case).
        extras: Other top-level keys, unparsed (read-only mapping).
        source: Where the sidecar came from (for messages).
        effector: Default task frame (``effector:``), or None.
        reference: Frame the default task is measured in (``reference:``), or None.
        home: Actuator values of the home configuration (``home:``, m or rad, in
            ``actuated`` order), or None.
        rows: Rows of the default task (``rows:``, as :func:`pkm.core.task.parse_axes`
            returns them), or None (chosen from the robot's motion at home).

    Raises:
        ClosureSpecError: ``pairs`` and ``types``, or ``joint_names`` and
            ``joint_types``, of different lengths; ``rows`` that are not task rows.
    """

    pairs: tuple[tuple[str, str], ...]
    types: tuple[str, ...]
    actuated: tuple[str, ...]
    joint_names: tuple[str, ...] = ()
    joint_types: tuple[str, ...] = ()
    extras: Mapping = field(default_factory=lambda: MappingProxyType({}))
    source: str = "<dict>"
    effector: str | None = None
    reference: str | None = None
    home: tuple[float, ...] | None = None
    rows: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.rows is not None:
            object.__setattr__(self, "rows", _task_rows(self.rows, self.source))
        if len(self.pairs) != len(self.types):
            raise ClosureSpecError(f"{self.source}: {len(self.pairs)} closure pair(s) but {len(self.types)} type(s)")
        if len(self.joint_names) != len(self.joint_types):
            raise ClosureSpecError(
                f"{self.source}: {len(self.joint_names)} joint_name(s) but {len(self.joint_types)} joint_type(s)"
            )

    def __reduce__(self):
        """Picklable (``extras`` is a read-only mapping view, which pickle refuses)."""
        return (
            _spec,
            (
                self.pairs,
                self.types,
                self.actuated,
                self.joint_names,
                self.joint_types,
                dict(self.extras),
                self.source,
                self.effector,
                self.reference,
                self.home,
                self.rows,
            ),
        )

    @property
    def conversions(self) -> dict[str, str]:
        """``joint_name`` -> ``joint_type``."""
        return dict(zip(self.joint_names, self.joint_types, strict=True))


def _spec(
    pairs,
    types,
    actuated,
    joint_names,
    joint_types,
    extras,
    source,
    effector=None,
    reference=None,
    home=None,
    rows=None,
) -> ClosureSpec:
    """The :class:`ClosureSpec` of :meth:`ClosureSpec.__reduce__` (every field: the default task and home too)."""
    return ClosureSpec(
        pairs,
        types,
        actuated,
        joint_names,
        joint_types,
        MappingProxyType(extras),
        source,
        effector,
        reference,
        home,
        rows,
    )


def sidecar_for(urdf_path) -> Path | None:
    """The sidecar found beside a URDF ``X.urdf``: ``X.closures.yaml``, else ``X.yaml``
    (the community names it ``robot.yaml`` beside ``robot.urdf``); None without one.

    Anything of that name counts, also a dangling symbolic link, a FIFO or a folder: reading
    it then fails with a clear error instead of loading the robot as a serial one."""
    p = Path(urdf_path)
    for cand in (p.with_name(p.stem + ".closures.yaml"), p.with_name(p.stem + ".yaml")):
        if os.path.lexists(cand):
            return cand
    return None


def _names(value, key: str, source: str) -> list[str]:
    if not isinstance(value, list):
        raise ClosureSpecError(f"{source}: '{key}' must be a list, got {type(value).__name__}")
    if len(value) > MAX_ENTRIES:
        raise ClosureSpecError(f"{source}: '{key}' has {len(value)} entries (at most {MAX_ENTRIES})")
    for i, v in enumerate(value):
        if not isinstance(v, str) or not v:
            raise ClosureSpecError(f"{source}: {key}[{i}] must be a non-empty name, got {brief(v)}")
    return list(value)


def _no_aliases(text: str, source: str) -> None:
    """Refuse YAML anchors/aliases (a few hundred bytes of aliases expand to gigabytes) and
    nesting deeper than :data:`MAX_DEPTH`, on the event stream (before anything recursive runs)."""
    depth = 0
    try:
        for ev in yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(ev, yaml.AliasEvent) or getattr(ev, "anchor", None) is not None:
                raise ClosureSpecError(f"{source}: YAML anchors and aliases are not supported in a closure sidecar")
            if isinstance(ev, yaml.CollectionStartEvent):
                depth += 1
                if depth > MAX_DEPTH:
                    raise ClosureSpecError(f"{source}: closure sidecar nested deeper than {MAX_DEPTH} levels")
            elif isinstance(ev, yaml.CollectionEndEvent):
                depth -= 1
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ClosureSpecError(f"{source}: malformed YAML: {brief(first, 200)}") from None


def _read(doc, source: str):
    """The sidecar as a Python object, from a path, YAML text/bytes or a mapping."""
    if isinstance(doc, os.PathLike) or (
        isinstance(doc, str) and "\n" not in doc and doc.strip().endswith((".yaml", ".yml"))
    ):
        path = Path(doc)
        source = str(path)
        doc = read_text_bounded(path, MAX_SIDECAR_BYTES, "closure sidecar", ClosureSpecError)
    if isinstance(doc, bytes):
        try:
            doc = doc.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ClosureSpecError(f"{source}: closure sidecar is not UTF-8: {exc}") from None
    if isinstance(doc, str):
        if len(doc) > MAX_SIDECAR_BYTES:
            raise ClosureSpecError(f"{source}: closure sidecar larger than {MAX_SIDECAR_BYTES} bytes")
        _no_aliases(doc, source)
        try:
            doc = yaml.safe_load(doc)
        except yaml.YAMLError as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ClosureSpecError(f"{source}: malformed YAML: {brief(first, 200)}") from None
    return doc, source


def parse_sidecar(doc, source: str = "<dict>") -> ClosureSpec:
    """Parse a sidecar given as a mapping, YAML text or a file path.

    Args:
        doc: A mapping, YAML text (str/bytes), or a path (str ending in .yaml/.yml, or PathLike).
        source: Name used in messages when ``doc`` is not a path.

    Returns:
        The :class:`ClosureSpec`.

    Raises:
        ClosureSpecError: malformed YAML, missing keys, lists of unequal length,
            unknown closure type or conversion, duplicate names; the message names the entry.
    """
    doc, source = _read(doc, source)
    if not isinstance(doc, dict):
        raise ClosureSpecError(f"{source}: a closure sidecar must be a mapping, got {type(doc).__name__}")
    for key in ("closed_loop", "type", "name_mot"):
        if key not in doc:
            raise ClosureSpecError(f"{source}: missing key '{key}'")
    loops = doc["closed_loop"]
    if not isinstance(loops, list):
        raise ClosureSpecError(f"{source}: 'closed_loop' must be a list of frame pairs")
    if len(loops) > MAX_CLOSURES:
        raise ClosureSpecError(f"{source}: 'closed_loop' has {len(loops)} closures (at most {MAX_CLOSURES})")
    pairs = []
    for i, pair in enumerate(loops):
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(x, str) and x for x in pair)):
            raise ClosureSpecError(f"{source}: closed_loop[{i}] must be a pair of frame names, got {brief(pair)}")
        if pair[0] == pair[1]:
            raise ClosureSpecError(f"{source}: closed_loop[{i}] closes frame {brief(pair[0])} on itself")
        pairs.append((pair[0], pair[1]))
    types = _names(doc["type"], "type", source)
    if len(types) != len(pairs):
        raise ClosureSpecError(f"{source}: 'type' has {len(types)} entries but 'closed_loop' has {len(pairs)}")
    for i, t in enumerate(types):
        if t.lower() not in _TYPES:
            raise ClosureSpecError(f"{source}: type[{i}] = {brief(t)} is not one of '3d', '6d'")
    types = [t.lower() for t in types]
    act = _names(doc["name_mot"], "name_mot", source)
    if len(set(act)) != len(act):
        dup = next(a for a in act if act.count(a) > 1)
        raise ClosureSpecError(f"{source}: name_mot lists joint {brief(dup)} twice")
    jn = _names(doc.get("joint_name") or [], "joint_name", source)
    jt = _names(doc.get("joint_type") or [], "joint_type", source)
    if len(jn) != len(jt):
        raise ClosureSpecError(f"{source}: 'joint_name' has {len(jn)} entries but 'joint_type' has {len(jt)}")
    if len(set(jn)) != len(jn):
        dup = next(a for a in jn if jn.count(a) > 1)
        raise ClosureSpecError(f"{source}: joint_name lists joint {brief(dup)} twice")
    jt = [t.upper() for t in jt]
    for i, t in enumerate(jt):
        if not CONVERSIONS.match(t) or (t.startswith("UJOINT_") and t[7] == t[8]):
            raise ClosureSpecError(
                f"{source}: joint_type[{i}] = {brief(t)} is not SPHERICAL, FIXED or UJOINT_ab (a != b in X, Y, Z)"
            )
    for i, j in enumerate(jn):
        if j in act:
            raise ClosureSpecError(f"{source}: joint_name[{i}] = {brief(j)} is an actuated joint (name_mot)")
    effector, reference = (_frame_name(doc.get(k), k, source) for k in ("effector", "reference"))
    home = _home_values(doc.get("home"), len(act), source)
    rows = _task_rows(doc.get("rows"), source)
    extras = MappingProxyType({k: v for k, v in doc.items() if k not in _KNOWN})
    return ClosureSpec(
        tuple(pairs), tuple(types), tuple(act), tuple(jn), tuple(jt), extras, source, effector, reference, home, rows
    )


def _task_rows(value, source: str) -> tuple[str, ...] | None:
    """The optional ``rows:`` of the default task (any spelling of :func:`pkm.core.task.parse_axes`)."""
    if value is None:
        return None
    try:
        return parse_axes(value)
    except PkmError as exc:
        raise ClosureSpecError(f"{source}: 'rows': {exc}") from None


def _frame_name(value, key: str, source: str) -> str | None:
    """An optional frame name (``effector:``, ``reference:``)."""
    if value is None:
        return None
    if not isinstance(value, str) or not value:
        raise ClosureSpecError(f"{source}: '{key}' must be a frame name, got {brief(value)}")
    return value


def _home_values(value, n: int, source: str) -> tuple[float, ...] | None:
    """The optional ``home:`` actuator values: n finite numbers (m or rad)."""
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != n:
        raise ClosureSpecError(f"{source}: 'home' must list {n} actuator value(s) (m or rad), got {brief(value)}")
    out = []
    for i, v in enumerate(value):
        try:
            x = float(v) if not isinstance(v, bool) and isinstance(v, (int, float)) else math.nan
        except OverflowError:  # an integer beyond float range
            x = math.nan
        if not math.isfinite(x):
            raise ClosureSpecError(f"{source}: home[{i}] must be a finite number (m or rad), got {brief(v)}")
        out.append(x)
    return tuple(out)


def find_frame(model: pin.Model, name: str) -> int | None:
    """Id of the frame called ``name``; when a body and a joint (or other frames) share the
    name, the body's frame (MJCF often names a body and its joint alike). None if absent.

    Raises:
        ClosureSpecError: several frames of that name and none, or several, are bodies.
    """
    same = [i for i, f in enumerate(model.frames) if f.name == name]
    if not same:
        return None
    bodies = [i for i in same if model.frames[i].type == pin.FrameType.BODY]
    pick = bodies or same
    if len(pick) > 1:
        raise ClosureSpecError(f"frame name {brief(name)} is ambiguous ({len(pick)} frames of one kind)")
    return pick[0]


def _frame_index(model: pin.Model) -> dict[str, int]:
    """{name: :func:`find_frame`'s answer} for every frame name, in one pass (an ambiguous name maps
    to -1: :func:`find_frame` raises its error when a closure uses it)."""
    groups: dict[str, list[int]] = {}
    for i, f in enumerate(model.frames):
        groups.setdefault(f.name, []).append(i)
    out: dict[str, int] = {}
    for name, same in groups.items():
        bodies = [i for i in same if model.frames[i].type == pin.FrameType.BODY]
        pick = bodies or same
        out[name] = pick[0] if len(pick) == 1 else -1
    return out


def build_constraint_models(model: pin.Model, spec: ClosureSpec) -> tuple:
    """Pinocchio constraint models for the closures of ``spec`` on ``model``.

    Raises:
        ClosureSpecError: a frame or an actuated joint is not in the model, both frames
            of a pair are on one body, or an actuated joint is not a 1-dof joint.
    """
    rows = sum(3 if t == "3d" else 6 for t in spec.types)
    if rows * model.nv > MAX_CONSTRAINT_ENTRIES:
        raise ClosureSpecError(
            f"{spec.source}: {len(spec.pairs)} closures ({rows} constraint rows) on nv = {model.nv}: a constraint "
            f"Jacobian of {rows * model.nv} entries, more than the limit {MAX_CONSTRAINT_ENTRIES} (rows x nv)"
        )
    out = []
    index = _frame_index(model) if len(spec.pairs) > 8 else None  # find_frame scans every frame
    for i, ((fa, fb), t) in enumerate(zip(spec.pairs, spec.types, strict=False)):
        ids = []
        for f in (fa, fb):
            k = find_frame(model, f) if index is None else index.get(f)
            if k == -1:
                k = find_frame(model, f)  # ambiguous: raises naming it
            if k is None:
                raise ClosureSpecError(f"{spec.source}: closed_loop[{i}] names unknown frame {brief(f)}")
            ids.append(k)
        fa_, fb_ = (model.frames[k] for k in ids)
        if fa_.parentJoint == fb_.parentJoint:
            raise ClosureSpecError(
                f"{spec.source}: closed_loop[{i}]: frames {brief(fa)} and {brief(fb)} are on the same body"
            )
        cls = pin.PointAnchorConstraintModel if t == "3d" else pin.FrameAnchorConstraintModel
        cm = cls(model, fa_.parentJoint, fa_.placement, fb_.parentJoint, fb_.placement)
        cm.name = f"{fa}={fb}"
        out.append(cm)
    for j in spec.actuated:
        if not model.existJointName(j) or j == "universe":
            raise ClosureSpecError(f"{spec.source}: name_mot names unknown joint {brief(j)}")
        jm = model.joints[model.getJointId(j)]
        if jm.nq != 1 or jm.nv != 1:
            raise ClosureSpecError(
                f"{spec.source}: actuated joint {brief(j)} must be a 1-dof prismatic or revolute joint"
            )
    return tuple(out)
